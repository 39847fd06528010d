// SPDX-License-Identifier: Apache-2.0
#include "lisn/modulation/baselines.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <regex>
#include <cstdio>
#include <vector>

namespace lisn {

std::optional<std::pair<double, double>> socialNavHint(const std::string& direction, const std::string& speed) {
  double w, v;
  if (direction == "left") w = 0.15;
  else if (direction == "straight") w = 0.0;
  else if (direction == "right") w = -0.15;
  else return std::nullopt;
  if (speed == "slow down") v = 0.15;
  else if (speed == "constant") v = 0.45;
  else if (speed == "speed up") v = 0.50;
  else if (speed == "stop") v = 0.0;
  else return std::nullopt;
  return std::make_pair(v, w);
}

std::optional<Vec2> perceivedTarget(const InstructionIntent& intent, const Observation& obs, std::string* what) {
  if (obs.perception) {
    if (!intent.follow.empty()) {
      const std::vector<std::string> names{intent.follow};
      for (const PerceivedInstance& p : obs.perception->segment(names))
        if (p.is_person) {
          if (what) *what = p.name;
          return p.position;
        }
    }
    if (!intent.go_to.empty()) {
      const PerceivedPoints pts = obs.perception->point(intent.go_to);
      if (!pts.world_points.empty()) {
        Vec2 mean = Vec2::Zero();
        for (const Vec2& q : pts.world_points) mean += q;
        if (what) *what = pts.name;
        return Vec2(mean / static_cast<double>(pts.world_points.size()));
      }
    }
  }
  if (obs.given_goal) {
    if (what) *what = "the given goal";
    return obs.given_goal;
  }
  return std::nullopt;
}

double vlmNavBearing(int k, const VlmNavCandidates& c) { return c.fov_rad / 2 - (k - 0.5) * c.fov_rad / c.count; }

std::vector<CandidateAction> vlmNavCandidates(const Observation& obs, const VlmNavCandidates& c) {
  if (!obs.candidates.empty()) return obs.candidates;
  std::vector<CandidateAction> rays;
  for (int k = 1; k <= c.count; ++k) rays.push_back({k, c.max_range, vlmNavBearing(k, c)});
  return rays;
}

std::optional<int> parseVlmNavAction(std::string_view text) {
  static const std::regex kAction(R"re(['"]?action['"]?\s*[:=]\s*['"]?(-?\d{1,6}))re", std::regex::icase);
  std::match_results<std::string_view::const_iterator> m;
  if (!std::regex_search(text.begin(), text.end(), m, kAction)) return std::nullopt;
  return std::stoi(m[1].str());
}

Modulation vlmNavActionModulation(int k, const Observation& obs, const VlmNavCandidates& c) {
  Modulation m;
  const Pose2& pose = obs.robot.pose;
  if (k == 0) {  // turn around on the spot
    m.goal = pose.position;
    m.goal_yaw = wrapAngle(pose.yaw + kPi);
    return m;
  }
  const std::vector<CandidateAction> cands = vlmNavCandidates(obs, c);
  for (const CandidateAction& a : cands)
    if (a.number == k) {
      m.goal = pose.position + a.range_m * unitFromAngle(pose.yaw + a.bearing_rad);
      return m;
    }
  std::string drawn;
  for (const CandidateAction& a : cands) drawn += std::to_string(a.number) + ", ";
  m.notes.push_back("vlm_nav: action " + std::to_string(k) + " is not one of the drawn actions (" + drawn + "0 = turn around)");
  return m;
}

Modulation VlmNavRules::compute(const Observation& obs) {
  const InstructionIntent intent = parseInstruction(obs.instruction);
  std::string what;
  const auto target = perceivedTarget(intent, obs, &what);
  const Pose2& pose = obs.robot.pose;
  const std::vector<CandidateAction> cands = vlmNavCandidates(obs, candidates_);
  char buf[160];
  if (!target || cands.empty()) {
    Modulation m = vlmNavActionModulation(0, obs, candidates_);
    m.text = target ? "{'action': 0}  (turn around: no navigable ray in view)" : "{'action': 0}  (turn around: the target is not in view)";
    return m;
  }
  // The drawn ray nearest to the target's bearing, as the VLM is asked to choose.
  const double bearing = wrapAngle(angleOf(*target - pose.position) - pose.yaw);
  const CandidateAction* best = &cands.front();
  for (const CandidateAction& a : cands)
    if (std::abs(wrapAngle(a.bearing_rad - bearing)) < std::abs(wrapAngle(best->bearing_rad - bearing))) best = &a;
  Modulation m = vlmNavActionModulation(best->number, obs, candidates_);
  std::snprintf(buf, sizeof buf, "{'action': %d}  (toward %s at %.0f deg)", best->number, what.c_str(), bearing * 180.0 / kPi);
  m.text = buf;
  return m;
}

std::optional<std::pair<std::string, std::string>> parseSocialNavReply(std::string_view text) {
  static const std::regex kMove(R"re(move\s+(left|straight|right)\s+with\s+(slow\s+down|constant|speed\s+up|stop))re",
                                std::regex::icase);
  std::match_results<std::string_view::const_iterator> m;
  if (!std::regex_search(text.begin(), text.end(), m, kMove)) return std::nullopt;
  auto words = [](std::string w) {
    std::string out;
    bool space = false;
    for (const char ch : w) {
      if (std::isspace(static_cast<unsigned char>(ch))) {
        space = true;
        continue;
      }
      if (space && !out.empty()) out += ' ';
      space = false;
      out += static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    }
    return out;
  };
  return std::make_pair(words(m[1].str()), words(m[2].str()));
}

std::optional<Vec2> socialNavGoal(const InstructionIntent& intent, const Observation& obs, std::string* what) {
  const auto target = perceivedTarget(intent, obs, what);
  if (target && !intent.follow.empty()) {
    // Following: stand off 2 m from the person, on the robot's side.
    const Vec2 away = normalizedOr(obs.robot.pose.position - *target, Vec2(1, 0));
    return Vec2(*target + 2.0 * away);
  }
  return target;
}

Modulation VlmSocialNavRules::compute(const Observation& obs) {
  Modulation m;
  const InstructionIntent intent = parseInstruction(obs.instruction);
  std::string what;
  const auto target = perceivedTarget(intent, obs, &what);
  m.goal = socialNavGoal(intent, obs);
  const Pose2& pose = obs.robot.pose;
  // The nearest person in view, and where.
  std::string direction = "straight", speed = "constant";
  if (obs.perception) {
    const std::vector<std::string> people{"person"};
    double nearest = 1e9, nearest_bearing = 0.0;
    for (const PerceivedInstance& p : obs.perception->segment(people)) {
      if (!intent.follow.empty() && p.name == what) continue;  // the one to follow is not in the way
      const double d = (p.position - pose.position).norm();
      const double b = wrapAngle(angleOf(p.position - pose.position) - pose.yaw);
      if (std::abs(b) < kPi / 6 && d < nearest) nearest = d, nearest_bearing = b;
    }
    if (nearest < 1.0) {
      speed = "stop";
      direction = nearest_bearing > 0 ? "right" : "left";
    } else if (nearest < 3.0) {
      speed = "slow down";
      direction = nearest_bearing > 0 ? "right" : "left";
    } else if (target) {
      const double b = wrapAngle(angleOf(*target - pose.position) - pose.yaw);
      direction = b > 0.26 ? "left" : (b < -0.26 ? "right" : "straight");
    }
  }
  m.velocity_hint = socialNavHint(direction, speed);
  m.text = "Move " + direction + " with " + speed;
  return m;
}

}  // namespace lisn

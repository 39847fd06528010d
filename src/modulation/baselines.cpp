// SPDX-License-Identifier: Apache-2.0
#include "lisn/modulation/baselines.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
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

namespace {

// Hand-written scanners: std::regex is slow and trips GCC 12's -Wmaybe-uninitialized under
// the sanitizers.
std::string lowered(std::string_view text) {
  std::string out(text);
  for (char& ch : out) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return out;
}

bool isSpace(char ch) { return std::isspace(static_cast<unsigned char>(ch)) != 0; }

// Skips spaces from `i`; then, if `word`'s words follow (any run of spaces between them),
// moves past them and returns true.
bool takeWords(const std::string& s, std::size_t& i, std::string_view word) {
  std::size_t j = i;
  while (j < s.size() && isSpace(s[j])) ++j;
  for (std::size_t k = 0; k < word.size(); ++k) {
    if (word[k] == ' ') {
      if (j >= s.size() || !isSpace(s[j])) return false;
      while (j < s.size() && isSpace(s[j])) ++j;
      continue;
    }
    if (j >= s.size() || s[j] != word[k]) return false;
    ++j;
  }
  i = j;
  return true;
}

}  // namespace

std::optional<int> parseVlmNavAction(std::string_view text) {
  const std::string s = lowered(text);
  for (std::size_t at = s.find("action"); at != std::string::npos; at = s.find("action", at + 1)) {
    std::size_t i = at + 6;
    if (i < s.size() && (s[i] == '\'' || s[i] == '"')) ++i;
    while (i < s.size() && isSpace(s[i])) ++i;
    if (i >= s.size() || (s[i] != ':' && s[i] != '=')) continue;
    ++i;
    while (i < s.size() && isSpace(s[i])) ++i;
    if (i < s.size() && (s[i] == '\'' || s[i] == '"')) ++i;
    const bool negative = i < s.size() && s[i] == '-';
    if (negative) ++i;
    int value = 0, digits = 0;
    for (; i < s.size() && std::isdigit(static_cast<unsigned char>(s[i])) && digits < 6; ++i, ++digits) value = 10 * value + (s[i] - '0');
    if (digits > 0) return negative ? -value : value;
  }
  return std::nullopt;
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

// Why the instruction grounds nothing, when it does not and no goal is given (a baseline's
// rules read it as the modulator's do).
namespace {
std::optional<std::string> notUnderstood(const InstructionIntent& intent, const Observation& obs) {
  if (intent.understood() || obs.given_goal) return std::nullopt;
  if (!intent.ungrounded.empty()) return "nothing in this scene is named in \"" + clippedForNote(intent.ungrounded.front()) + "\"";
  return std::string("no follow, go-to, avoid, stay-in or wait intent");
}
}  // namespace

Modulation VlmNavRules::compute(const Observation& obs) {
  Modulation m = decide(obs);
  m.not_understood = notUnderstood(parseInstruction(obs), obs);
  return m;
}

Modulation VlmNavRules::decide(const Observation& obs) {
  const InstructionIntent intent = parseInstruction(obs);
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
  static constexpr std::string_view kDirections[] = {"left", "straight", "right"};
  static constexpr std::string_view kSpeeds[] = {"slow down", "constant", "speed up", "stop"};
  const std::string s = lowered(text);
  for (std::size_t at = s.find("move"); at != std::string::npos; at = s.find("move", at + 1)) {
    std::size_t i = at + 4;
    if (i >= s.size() || !isSpace(s[i])) continue;
    for (std::string_view d : kDirections) {
      std::size_t j = i;
      if (!takeWords(s, j, d) || !takeWords(s, j, "with")) continue;
      if (j >= s.size() || !isSpace(s[j])) continue;
      for (std::string_view v : kSpeeds) {
        std::size_t k = j;
        if (takeWords(s, k, v)) return std::make_pair(std::string(d), std::string(v));
      }
    }
  }
  return std::nullopt;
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
  const InstructionIntent intent = parseInstruction(obs);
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
  m.not_understood = notUnderstood(intent, obs);
  return m;
}

}  // namespace lisn

// SPDX-License-Identifier: Apache-2.0
#include "lisn/modulation/baselines.hpp"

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

Modulation VlmNavRules::compute(const Observation& obs) {
  Modulation m;
  const InstructionIntent intent = parseInstruction(obs.instruction);
  std::string what;
  const auto target = perceivedTarget(intent, obs, &what);
  const Pose2& pose = obs.robot.pose;
  char buf[160];
  if (!target) {
    // "0 = turn around": nothing to aim at in view.
    m.goal = pose.position;
    m.goal_yaw = wrapAngle(pose.yaw + kPi);
    m.text = "{'action': 0}  (turn around: the target is not in view)";
    return m;
  }
  const double bearing = wrapAngle(angleOf(*target - pose.position) - pose.yaw);
  const int n = candidates_.count;
  int best = 1;
  double best_err = 1e9, best_bearing = 0.0;
  for (int k = 1; k <= n; ++k) {  // numbered left to right as drawn
    const double b = candidates_.fov_rad / 2 - (k - 0.5) * candidates_.fov_rad / n;
    const double err = std::abs(wrapAngle(b - bearing));
    if (err < best_err) best_err = err, best = k, best_bearing = b;
  }
  const double range = std::clamp((*target - pose.position).norm(), candidates_.min_range, candidates_.max_range);
  m.goal = pose.position + range * unitFromAngle(pose.yaw + best_bearing);
  std::snprintf(buf, sizeof buf, "{'action': %d}  (toward %s at %.0f deg)", best, what.c_str(), bearing * 180.0 / kPi);
  m.text = buf;
  return m;
}

Modulation VlmSocialNavRules::compute(const Observation& obs) {
  Modulation m;
  const InstructionIntent intent = parseInstruction(obs.instruction);
  std::string what;
  const auto target = perceivedTarget(intent, obs, &what);
  const Pose2& pose = obs.robot.pose;
  if (target && !intent.follow.empty()) {
    // Following: stand off 2 m from the person, on the robot's side.
    const Vec2 away = normalizedOr(pose.position - *target, Vec2(1, 0));
    m.goal = *target + 2.0 * away;
  } else if (target) {
    m.goal = *target;
  }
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

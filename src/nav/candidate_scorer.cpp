// SPDX-License-Identifier: Apache-2.0
#include "lisn/nav/candidate_scorer.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace lisn {
namespace {

struct Velocity {
  double v = 0.0, w = 0.0;
};

// The smallest forward distance to a LiDAR return within ±30° of the heading.
double frontClearance(const Pose2& pose, std::span<const Vec2> scan) {
  double best = std::numeric_limits<double>::infinity();
  for (const Vec2& o : scan) {
    const Vec2 rel = pose.toLocal(o);
    if (rel.x() > 0.0 && std::abs(std::atan2(rel.y(), rel.x())) < kPi / 6) best = std::min(best, rel.norm());
  }
  return best;
}

Velocity scoreCandidates(const RobotState& robot, const std::optional<Vec2>& goal, std::span<const Vec2> scan, double radius,
                         const std::optional<std::pair<double, double>>& hint) {
  static constexpr std::array<std::pair<double, double>, 14> kCandidates{{{0.25, 0.5}, {0.25, -0.5}, {0.25, 0.25}, {0.25, -0.25},
                                                                           {0.25, 0.0}, {0.10, 0.6}, {0.10, -0.6}, {0.10, 0.0},
                                                                           {0.0, 0.7}, {0.0, -0.7}, {0.0, 0.0}, {-0.10, 0.3},
                                                                           {-0.10, -0.3}, {-0.10, 0.0}}};
  Velocity best;
  if (!goal && !hint) {
    best.w = 0.5;  // nothing to go for: turn and look
    return best;
  }
  double best_cost = std::numeric_limits<double>::infinity();
  const double now_dist = goal ? (*goal - robot.pose.position).norm() : 0.0;
  for (const auto& [v, w] : kCandidates) {
    Pose2 p = robot.pose;
    double clearance = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 10; ++k) {
      p.position += v * 0.1 * unitFromAngle(p.yaw + 0.05 * w);
      p.yaw = wrapAngle(p.yaw + 0.1 * w);
      for (const Vec2& o : scan)
        if ((o - robot.pose.position).squaredNorm() < 9.0) clearance = std::min(clearance, (o - p.position).norm() - radius);
    }
    const double c_obst = clearance <= 0.0 ? 100.0 : std::max(0.0, 1.0 - clearance / 1.0);
    double c_goal = 0.0;
    if (goal) {
      const double progress = (now_dist - (*goal - p.position).norm()) / 0.5;  // 0.5 m/s·1 s = 1
      c_goal = -progress + 0.5 * std::abs(wrapAngle(angleOf(*goal - p.position) - p.yaw)) / kPi;
    }
    const double social = hint ? std::abs(v - hint->first) + std::abs(w - hint->second) : 0.0;
    const double cost = 0.3 * c_goal + 1.0 * c_obst + 0.8 * social;
    if (cost < best_cost) best_cost = cost, best.v = v, best.w = w;
  }
  if (hint) best.w += 0.45 * (hint->second - best.w);
  best.v = std::clamp(best.v, -0.5, 0.5);
  best.w = std::clamp(best.w, -1.2, 1.2);
  return best;
}

}  // namespace

NavCommand CandidateScorer::step(const FastLoopStep& s) {
  const double t = s.in.time_s;
  if (t >= hold_until_) {
    std::optional<std::pair<double, double>> fresh;
    if (s.hint && t - s.hint->at_s <= kHintLifetimeS) fresh = std::make_pair(s.hint->linear, s.hint->angular);
    std::optional<Vec2> goal;
    if (s.goal) goal = s.goal->position;
    const Velocity c = scoreCandidates(s.in.robot, goal, s.in.scan.points, s.robot_radius, fresh);
    held_v_ = c.v, held_w_ = c.w;
    hold_until_ = t + kActionHoldS;
  }
  NavCommand out;
  out.linear = held_v_, out.angular = held_w_;
  if (out.linear > 0.0 && frontClearance(s.in.robot.pose, s.in.scan.points) < kDepthEStopM) out.linear = 0.0;
  return out;
}

}  // namespace lisn

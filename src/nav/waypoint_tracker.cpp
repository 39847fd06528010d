// SPDX-License-Identifier: Apache-2.0
#include "lisn/nav/waypoint_tracker.hpp"

#include <algorithm>
#include <cmath>

namespace lisn {

std::pair<NavGoal, std::string_view> WaypointTracker::takeGoal(const NavGoal& requested, const NavInput& in,
                                                               double robot_radius) const {
  if (requested.yaw) return {requested, "goal"};  // "turn around": a heading, not a ray
  // Clip the chosen ray to the free distance the LiDAR sees along it (robot radius + 0.1 m
  // of clearance).
  const Vec2 from = in.robot.pose.position;
  const Vec2 dir = normalizedOr(requested.position - from, Vec2::Zero());
  double free = (requested.position - from).norm();
  for (const Vec2& o : in.scan.points) {
    const Vec2 rel = o - from;
    const double along = rel.dot(dir);
    if (along > 0.0 && std::abs(rel.x() * dir.y() - rel.y() * dir.x()) < robot_radius + 0.1)
      free = std::min(free, along - robot_radius - 0.1);
  }
  return {NavGoal{from + std::max(0.0, free) * dir, std::nullopt}, "waypoint"};
}

NavCommand WaypointTracker::step(const FastLoopStep& s) {
  NavCommand c;
  if (!s.goal) return c;
  const RobotState& robot = s.in.robot;
  const Vec2 to = s.goal->position - robot.pose.position;
  const double dist = to.norm();
  if (dist < 0.15) {
    const double err = s.goal->yaw ? wrapAngle(*s.goal->yaw - robot.pose.yaw) : 0.0;
    if (std::abs(err) < 0.2) c.arrived = true;
    else c.angular = std::clamp(1.5 * err, -1.0, 1.0);
    return c;
  }
  const double alpha = wrapAngle(angleOf(to) - robot.pose.yaw);
  c.angular = std::clamp(1.5 * alpha, -1.0, 1.0);
  if (std::abs(alpha) < 0.25) c.linear = std::min(0.5, dist);
  for (const Vec2& o : s.in.scan.points) {
    const Vec2 rel = robot.pose.toLocal(o);
    if (rel.x() > 0.0 && rel.x() < s.robot_radius + 0.25 && std::abs(rel.y()) < s.robot_radius + 0.05) c.linear = 0.0;
  }
  return c;
}

}  // namespace lisn

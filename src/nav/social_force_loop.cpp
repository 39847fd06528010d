// SPDX-License-Identifier: Apache-2.0
#include "lisn/nav/social_force_loop.hpp"

namespace lisn {

NavCommand SocialForceLoop::step(const FastLoopStep& s) {
  ControllerInput in;
  in.robot = s.in.robot;
  in.people = s.in.people;
  in.obstacle_points = s.obstacle_points;
  in.time_s = s.in.time_s;
  in.goal_yaw = s.target.yaw;
  if (s.target.follow_id) {
    in.follow_target_id = s.target.follow_id;
    in.follow_band = s.target.band;
  }
  NavCommand out;
  if (s.target.position) {
    out.replanned = s.planner.update(s.costmap, s.in.time_s, s.in.robot.pose.position, *s.target.position);
    if (s.planner.result().ok()) in.path = s.planner.result().path;
  }
  const ControllerCommand cmd = s.controller.computeCommand(in);
  out.linear = cmd.linear;
  out.angular = cmd.angular;
  return out;
}

}  // namespace lisn

// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// The robot's state and the people it tracks: what the fast loop and the slow loop both read.

#include "lisn/core/geometry.hpp"

namespace lisn {

/// The robot's state as odometry gives it.
struct RobotState {
  Pose2 pose{};                 ///< map frame
  double linear_velocity = 0.0;   ///< m/s along the heading
  double angular_velocity = 0.0;  ///< rad/s
};

/// A person the robot's perception tracks (map frame).
struct TrackedPerson {
  int id = 0;
  Vec2 position = Vec2::Zero();  ///< m
  Vec2 velocity = Vec2::Zero();  ///< m/s
};

}  // namespace lisn

// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// The fast loop's interface: what a method does at control rate with the last modulation.
/// The Navigator owns the shared parts (costmap, planner, controller, goal, follow target,
/// the modulations waiting to apply) and hands each tick to one FastLoop:
///   SocialForceLoop  costmap → A* → SFM controller (Social-Nav-Modulator, the plain-SFM ablation)
///   WaypointTracker  VLM-Nav: drive to the slow loop's waypoint, no costmap, no SFM
///   CandidateScorer  VLM-Social-Nav: 14 scored candidate (v, ω) biased by the slow loop's hint
/// A user's own fast loop implements this interface and is registered with its method
/// (lisn/nav/methods.hpp).

#include "lisn/core/costmap.hpp"
#include "lisn/core/planner.hpp"
#include "lisn/core/sfm_controller.hpp"

#include <optional>
#include <span>
#include <string_view>
#include <utility>

namespace lisn {

/// A person or object the robot tracks by id (map frame): what semantic marks attach to.
struct TrackedObject {
  int id = 0;
  Vec2 position = Vec2::Zero();
};

/// One LiDAR scan as the fast loop reads it. `stamp_s` tells scans apart: the costmap marks a
/// scan once, the first time a tick or Navigator::addScan sees its stamp.
struct ScanInput {
  Vec2 origin = Vec2::Zero();       ///< the sensor's position, map frame
  std::span<const Vec2> points{};   ///< beam end points, map frame; at range_m: no return
  double range_m = 30.0;
  double stamp_s = 0.0;
};

/// What one tick reads. Spans are not copied: they must outlive the call only.
struct NavInput {
  double time_s = 0.0;
  RobotState robot{};
  ScanInput scan{};
  std::span<const TrackedPerson> people{};  ///< the people perception tracks: the SFM avoids them
  /// The people and objects perception has this tick, by id: marks move with them. An id
  /// missing from it is out of view; the navigator remembers where it was last seen.
  std::span<const TrackedObject> tracks{};
};

/// Where the robot is sent: a point, and optionally the heading to end with.
struct NavGoal {
  Vec2 position = Vec2::Zero();
  std::optional<double> yaw;
};

/// A velocity suggestion from the slow loop (VLM-Social-Nav's "Move DIRECTION with SPEED").
struct VelocityHint {
  double linear = 0.0;   ///< m/s
  double angular = 0.0;  ///< rad/s
  double at_s = 0.0;     ///< when it was applied
};

/// The tick's goal once the follow band is resolved: hold inside the band, else approach to
/// its middle, facing the target.
struct TickGoal {
  std::optional<Vec2> position;
  std::optional<double> yaw;
  std::optional<int> follow_id;  ///< the follow target, when it is tracked this tick
  FollowBand band{};
};

/// Everything a fast loop may read or drive in one tick.
struct FastLoopStep {
  const NavInput& in;
  /// What the robot must not touch: the scan's returns, and points along the edges of the
  /// regions the slow loop said to avoid (floor markings the LiDAR cannot see) near the robot.
  std::span<const Vec2> obstacle_points;
  const TickGoal& target;             ///< the social-force loop's goal
  const std::optional<NavGoal>& goal; ///< the goal as the modulation set it (the baselines drive to it)
  const std::optional<VelocityHint>& hint;
  const LayeredCostmap& costmap;
  GlobalPlanner& planner;
  SfmController& controller;
  double robot_radius = 0.0;
};

/// A tick's command.
struct NavCommand {
  double linear = 0.0;     ///< v, m/s
  double angular = 0.0;    ///< ω, rad/s
  bool replanned = false;  ///< the global path is new (Navigator::plan())
  bool arrived = false;    ///< the loop reached its goal, which the navigator then drops
};

class FastLoop {
 public:
  virtual ~FastLoop() = default;
  /// How a modulation's goal becomes the loop's: by default as given. Returns the goal and the
  /// word for the record ("goal", or VLM-Nav's "waypoint").
  [[nodiscard]] virtual std::pair<NavGoal, std::string_view> takeGoal(const NavGoal& requested, const NavInput&,
                                                                      double /*robot_radius*/) const {
    return {requested, "goal"};
  }
  virtual NavCommand step(const FastLoopStep& s) = 0;
};

}  // namespace lisn

// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// A data test of a task: can each scenario be succeeded by legal means at all? Run on the
/// shipped tasks by the tests, and on any task by `lisn_bench --check`. Per scenario:
///   - the success region admits the robot: some pose in it (a 5 cm grid over the goal circle
///     or region) outside every forbidden region, with at least `clearance_m` between the
///     robot's body and the walls, the objects and the dynamic objects where they start;
///   - a follow subject is still within reach when the first reply can come: after
///     `first_reply_s` of the scenario (repeat 0's initial conditions, the robot standing at its
///     start), within the tracking range of the robot's start and in line of sight of it.
///   - the goal can be seen: when the slow loop must find it (the task does not hand it the
///     goal), some pose the robot can drive to from its start (a 0.25 m grid, breadth first
///     over legal poses) has the goal point, or a corner or the centre of the goal object or
///     region, within `view_range_m` and in line of sight through the walls and objects.
///     Line of sight, not the camera: a target seen only at a grazing angle, or too small in
///     the image, passes.

#include "lisn/sim/scene.hpp"

#include <string>
#include <vector>

namespace lisn::sim {

struct FeasibilityOptions {
  double robot_radius_m = 0.267;
  double clearance_m = 0.1;
  double first_reply_s = 7.09;     ///< the modulator's default latency (the paper's Table III)
  double tracking_range_m = 10.0;  ///< EpisodeConfig::people_tracking_range_m
  double view_range_m = 10.0;      ///< how far a go-to target may be seen from (the explorer's view range)
};

struct ScenarioFeasibility {
  int scenario = 1;  ///< 1-based
  std::string name;
  std::vector<std::string> problems;  ///< empty: feasible as far as checked
  [[nodiscard]] bool ok() const { return problems.empty(); }
};

std::vector<ScenarioFeasibility> checkFeasibility(const Task& task, const FeasibilityOptions& options = {});

}  // namespace lisn::sim

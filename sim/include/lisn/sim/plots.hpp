// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// The SVG plots lisn_bench writes (docs/benchmark.md): an episode's (the scene in its own
/// colours with its labels, the success test, the start and the scenario's goal, the people's
/// paths with the follow subject in magenta, moving objects, the robot's path, collisions, a
/// legend and a scale) and a task's overview (every episode's robot path, one colour per
/// method, a legend of the methods that ran).

#include "lisn/sim/episode.hpp"
#include "lisn/sim/scene.hpp"

#include <span>
#include <string>

namespace lisn::sim {

std::string episodeSvg(const Task& task, const EpisodeResult& result);

/// One robot path of an overview, and the method that drove it.
struct PlottedRun {
  std::string method;
  std::vector<Vec2> path;  ///< the robot's positions to draw, in the map frame
};
/// Every third sample of the robot's recorded path, in millimetres as the trajectory file has
/// it: the overview of a resumed run, drawn partly from those files, is the same picture.
std::vector<Vec2> plottedPath(const EpisodeRecord& record);
std::string overviewSvg(const Task& task, std::span<const PlottedRun> runs);

}  // namespace lisn::sim

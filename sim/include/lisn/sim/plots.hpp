// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// The SVG plots lisn_bench writes: an episode's (regions, objects, walls, the people's paths
/// with the follow subject in magenta, the robot's path from blue to red, collisions) and a
/// task's overview (every episode's robot path, one colour per method).

#include "lisn/sim/episode.hpp"
#include "lisn/sim/scene.hpp"

#include <span>
#include <string>

namespace lisn::sim {

std::string episodeSvg(const Task& task, const EpisodeResult& result);

/// One robot path of an overview, and the method that drove it.
struct PlottedRun {
  std::string method;
  const EpisodeResult* result = nullptr;
};
std::string overviewSvg(const Task& task, std::span<const PlottedRun> runs);

}  // namespace lisn::sim

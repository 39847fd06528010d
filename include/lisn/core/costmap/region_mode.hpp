// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// How a marked region's cost applies (a header of its own: the modulation types need it
/// without the costmap).

#include <cstdint>

namespace lisn {

/// What a region mark asks of the planner.
enum class RegionMode : std::uint8_t {
  kAvoid,   ///< cells inside get `cost` (lethal by default: never enter)
  kPrefer,  ///< cells outside every preferred polygon get `cost` (stay inside if you can)
};

}  // namespace lisn

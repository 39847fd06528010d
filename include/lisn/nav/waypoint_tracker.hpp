// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// VLM-Nav's fast loop (Goetting et al.): a "simple tracker" to the slow loop's waypoint —
/// turn toward it, then drive at 0.5 m/s; stop for a LiDAR return within the robot's width
/// just ahead. No costmap, no SFM. A chosen candidate ray ends on navigable floor: the
/// waypoint is clipped to the free distance the LiDAR sees along it.

#include "lisn/nav/fast_loop.hpp"

namespace lisn {

class WaypointTracker final : public FastLoop {
 public:
  [[nodiscard]] std::pair<NavGoal, std::string_view> takeGoal(const NavGoal& requested, const NavInput& in,
                                                              double robot_radius) const override;
  NavCommand step(const FastLoopStep& s) override;
};

}  // namespace lisn

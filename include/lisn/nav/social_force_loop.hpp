// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// Social-Nav-Modulator's fast loop (and the plain-SFM ablation's): the layered costmap → the
/// global planner (A*, replanned on its rules) → the SFM controller, which follows the path,
/// avoids the tracked people and the LiDAR returns, and keeps the follow band.

#include "lisn/nav/fast_loop.hpp"

namespace lisn {

class SocialForceLoop final : public FastLoop {
 public:
  NavCommand step(const FastLoopStep& s) override;
};

}  // namespace lisn

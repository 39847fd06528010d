// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// VLM-Social-Nav's fast loop (Song et al.; docs/reference.md §5): 14 candidate (v, ω), each
/// rolled out for 1 s and scored α·C_goal + β·C_obst + γ·(w_l|v − v_h| + w_a|ω − ω_h|) with
/// α 0.3, β 1.0, γ 0.8, w_l = w_a = 1, at 10 Hz, the winner held for 0.8 s. The obstacle term
/// is each candidate's own (the reference's was the same for every candidate); after the
/// argmin, ω is pulled 0.45 of the way toward ω_h. A suggestion expires after 2 s; a depth
/// e-stop holds v at 0 for a return within 0.55 m ahead.

#include "lisn/nav/fast_loop.hpp"

namespace lisn {

class CandidateScorer final : public FastLoop {
 public:
  static constexpr double kHintLifetimeS = 2.0;  ///< a suggestion expires
  static constexpr double kActionHoldS = 0.8;    ///< the chosen action is held
  static constexpr double kDepthEStopM = 0.55;   ///< the depth e-stop

  NavCommand step(const FastLoopStep& s) override;

 private:
  double hold_until_ = -1e9;
  double held_v_ = 0.0, held_w_ = 0.0;
};

}  // namespace lisn

// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// The follow band the slow loop sets and the SFM keeps (a header of its own: the modulation
/// types need it without the force model).

namespace lisn {

/// The LISN paper's follow band: for the designated target at distance d (centre to centre),
/// F = k_rep·[d_min − d]₊·(−ê) + k_att·[d − d_max]₊·ê, ê the unit vector toward the target.
/// Defaults are ours (the paper gives none): a band around the subject score's d_opt = 2 m.
struct FollowBand {
  double k_rep = 5.0;   ///< repulsion gain inside d_min, 1/s²
  double k_att = 1.0;   ///< attraction gain beyond d_max, 1/s²
  double d_min = 1.5;   ///< m, ≥ 0
  double d_max = 2.5;   ///< m, ≥ d_min
};

}  // namespace lisn

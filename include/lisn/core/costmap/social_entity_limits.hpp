// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// The ranges of a social entity (a header of its own: the tools and their schemas state them
/// without the costmap).

namespace lisn {

/// The ranges every social entity is held to: by the costmap, by the tools that make entities
/// and by the schemas the model reads (lisn::ToolDispatcher::schemasJson), one source for all.
struct SocialEntityLimits {
  static constexpr double kMaxCost = 254.0;             ///< C_base and band costs ∈ [0, this]
  static constexpr double kMaxInflationRadius = 5.0;    ///< R ∈ [0, this] m
  static constexpr double kMaxDecayRate = 5.0;          ///< λ ∈ [0, this] 1/m
  static constexpr double kMaxBandDistance = 5.0;       ///< a follow band's d_max ≤ this, m
};

}  // namespace lisn

// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// Nav2's named costs: 0 free … 252 increasingly costly, 253 inscribed, 254 lethal, 255 unknown.

#include <cstdint>

namespace lisn {

/// Nav2's named costs.
namespace cost {
inline constexpr std::uint8_t kFree = 0;
inline constexpr std::uint8_t kMaxNonLethal = 252;  ///< the largest cost a robot may stand on
inline constexpr std::uint8_t kInscribed = 253;
inline constexpr std::uint8_t kLethal = 254;
inline constexpr std::uint8_t kUnknown = 255;
}  // namespace cost

}  // namespace lisn

// SPDX-License-Identifier: Apache-2.0
#pragma once
// Small hand-made scenes shared by the simulator and camera tests.

#include "lisn/sim/scene.hpp"

namespace lisn::sim::testing {

// A 20 m × 20 m box centred on the origin with one wall across x = 5 from y = −5 to 5.
inline Scene boxScene() {
  Scene s;
  s.name = "box";
  s.bounds_min = Vec2(-10.5, -10.5);
  s.bounds_max = Vec2(10.5, 10.5);
  const Vec2 c[4] = {Vec2(-10, -10), Vec2(10, -10), Vec2(10, 10), Vec2(-10, 10)};
  for (int i = 0; i < 4; ++i) s.walls.push_back({c[i], c[(i + 1) % 4]});
  s.walls.push_back({Vec2(5, -5), Vec2(5, 5)});
  return s;
}

}  // namespace lisn::sim::testing

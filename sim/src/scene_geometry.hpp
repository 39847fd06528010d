// SPDX-License-Identifier: Apache-2.0
#pragma once
// Private to the simulator: distances to a scene's static geometry (walls and object outlines).

#include "lisn/sim/scene.hpp"

#include <algorithm>
#include <limits>

namespace lisn::sim {

/// Distance from p to the nearest wall or object edge; 0 inside an object.
inline double staticClearance(const Scene& scene, const Vec2& p) {
  double best = std::numeric_limits<double>::infinity();
  auto seg = [&](const Vec2& a, const Vec2& b) {
    const Vec2 ab = b - a;
    const double len2 = ab.squaredNorm();
    const double s = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    best = std::min(best, (a + s * ab - p).norm());
  };
  for (const Wall& w : scene.walls) seg(w.a, w.b);
  for (const SceneObject& o : scene.objects) {
    if (containsPoint(o.polygon, p)) return 0.0;
    for (std::size_t k = 0; k < o.polygon.size(); ++k) seg(o.polygon[k], o.polygon[(k + 1) % o.polygon.size()]);
  }
  return best;
}

}  // namespace lisn::sim

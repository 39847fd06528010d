// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// Simple polygons (regions: patient rooms, yellow-line zones): area, containment, validity.
/// A polygon is its vertex list in order (either orientation), implicitly closed; the first
/// vertex is not repeated at the end.

#include "lisn/core/geometry.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <span>
#include <string>

namespace lisn {

/// Signed area by the shoelace formula, m² (positive when counter-clockwise).
inline double signedArea(std::span<const Vec2> polygon) {
  double twice = 0.0;
  for (std::size_t i = 0, n = polygon.size(); i < n; ++i) {
    const Vec2& a = polygon[i];
    const Vec2& b = polygon[(i + 1) % n];
    twice += a.x() * b.y() - b.x() * a.y();
  }
  return 0.5 * twice;
}

/// Even-odd containment. Points exactly on an edge count as inside for edges whose lower
/// end they share (the usual half-open rule), so adjacent polygons never both contain them.
/// The mean of a polygon's vertices: where its label goes (inside it for the convex rooms and
/// zones of the scenes; not the area centroid). The origin for no vertices.
inline Vec2 vertexMean(std::span<const Vec2> polygon) {
  Vec2 c = Vec2::Zero();
  for (const Vec2& v : polygon) c += v;
  return polygon.empty() ? c : Vec2(c / static_cast<double>(polygon.size()));
}

inline bool containsPoint(std::span<const Vec2> polygon, const Vec2& p) {
  bool inside = false;
  for (std::size_t i = 0, n = polygon.size(), j = n - 1; i < n; j = i++) {
    const Vec2& a = polygon[i];
    const Vec2& b = polygon[j];
    if ((a.y() > p.y()) != (b.y() > p.y())) {
      const double x_cross = a.x() + (p.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y());
      if (p.x() < x_cross) inside = !inside;
    }
  }
  return inside;
}

/// Why `polygon` is not a usable region (fewer than 3 vertices, a non-finite vertex, zero
/// area), or an empty string when it is.
/// The distance from `p` to the nearest point of the polygon's boundary.
inline double distanceToBoundary(std::span<const Vec2> polygon, const Vec2& p) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < polygon.size(); ++i) {
    const Vec2& a = polygon[i];
    const Vec2& b = polygon[(i + 1) % polygon.size()];
    const Vec2 ab = b - a;
    const double len2 = ab.squaredNorm();
    const double t = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    best = std::min(best, (a + t * ab - p).norm());
  }
  return best;
}

inline std::string polygonProblem(std::span<const Vec2> polygon) {
  if (polygon.size() < 3)
    return "a polygon needs at least 3 vertices, got " + std::to_string(polygon.size());
  for (std::size_t i = 0; i < polygon.size(); ++i)
    if (!allFinite(polygon[i])) return "vertex " + std::to_string(i) + " is not finite";
  if (std::abs(signedArea(polygon)) < 1e-9) return "the polygon has zero area (its vertices are collinear)";
  return {};
}

/// Axis-aligned rectangle [x0, x1] × [y0, y1] as a counter-clockwise polygon.
inline std::array<Vec2, 4> rectangle(double x0, double y0, double x1, double y1) {
  return {Vec2(x0, y0), Vec2(x1, y0), Vec2(x1, y1), Vec2(x0, y1)};
}

}  // namespace lisn

// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// The 2D grid under the costmap: geometry (resolution, origin, size), cells, cell boxes,
/// world↔cell conversion and rasterisation of segments and polygons.
///
/// Conventions: cell (i, j) covers [origin.x + i·res, origin.x + (i+1)·res) ×
/// [origin.y + j·res, origin.y + (j+1)·res): lower and left borders belong to the cell, so a
/// point on a border between two cells is in the one above/right of it, and a point on the
/// map's upper or right border is outside. Cells are stored row-major (index = j·width + i).

#include "lisn/core/geometry.hpp"
#include "lisn/core/polygon.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <optional>
#include <span>
#include <vector>

namespace lisn {

/// A grid cell by column x and row y (may lie outside a grid: check with contains()).
struct Cell {
  int x = 0;
  int y = 0;
  bool operator==(const Cell&) const = default;
};

/// An inclusive box of cells [min_x, max_x] × [min_y, max_y]; empty when min > max.
struct CellBounds {
  int min_x = 1, min_y = 1, max_x = 0, max_y = 0;  // empty by default

  static CellBounds around(Cell c, int radius) { return {c.x - radius, c.y - radius, c.x + radius, c.y + radius}; }
  [[nodiscard]] bool empty() const { return min_x > max_x || min_y > max_y; }
  [[nodiscard]] std::int64_t area() const {
    return empty() ? 0 : std::int64_t{max_x - min_x + 1} * std::int64_t{max_y - min_y + 1};
  }
  /// The smallest box holding both.
  void expand(const CellBounds& o) {
    if (o.empty()) return;
    if (empty()) {
      *this = o;
      return;
    }
    min_x = std::min(min_x, o.min_x), min_y = std::min(min_y, o.min_y);
    max_x = std::max(max_x, o.max_x), max_y = std::max(max_y, o.max_y);
  }
  [[nodiscard]] CellBounds grown(int r) const {
    return empty() ? *this : CellBounds{min_x - r, min_y - r, max_x + r, max_y + r};
  }
  [[nodiscard]] CellBounds intersection(const CellBounds& o) const {
    return {std::max(min_x, o.min_x), std::max(min_y, o.min_y), std::min(max_x, o.max_x), std::min(max_y, o.max_y)};
  }
  [[nodiscard]] bool intersects(const CellBounds& o) const { return !intersection(o).empty(); }
  bool operator==(const CellBounds&) const = default;
};

/// Grid geometry: `width` × `height` cells of `resolution` metres, cell (0, 0)'s lower-left
/// corner at `origin` (map frame).
struct GridGeometry {
  double resolution = 0.05;  ///< m per cell, > 0
  Vec2 origin = Vec2::Zero();  ///< m
  int width = 0;             ///< cells along x
  int height = 0;            ///< cells along y

  /// The smallest grid of `resolution` holding the box [lo, hi] (origin at lo).
  static GridGeometry covering(const Vec2& lo, const Vec2& hi, double resolution) {
    GridGeometry g;
    g.resolution = resolution;
    g.origin = lo;
    g.width = std::max(1, static_cast<int>(std::ceil((hi.x() - lo.x()) / resolution - 1e-9)));
    g.height = std::max(1, static_cast<int>(std::ceil((hi.y() - lo.y()) / resolution - 1e-9)));
    return g;
  }

  [[nodiscard]] std::size_t cellCount() const { return static_cast<std::size_t>(width) * static_cast<std::size_t>(height); }
  [[nodiscard]] bool contains(Cell c) const { return c.x >= 0 && c.y >= 0 && c.x < width && c.y < height; }
  [[nodiscard]] std::size_t index(Cell c) const {
    return static_cast<std::size_t>(c.y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(c.x);
  }
  [[nodiscard]] Cell cellAt(std::size_t index) const {
    return {static_cast<int>(index % static_cast<std::size_t>(width)), static_cast<int>(index / static_cast<std::size_t>(width))};
  }
  /// The cell holding `p`, which may be outside the grid (saturated to ±2^30 for huge or
  /// non-finite input, so it never overflows).
  [[nodiscard]] Cell cellOf(const Vec2& p) const {
    auto axis = [this](double v, double o) {
      const double f = std::floor((v - o) / resolution);
      if (!(f > -1073741824.0)) return -1073741824;  // also NaN
      if (f > 1073741824.0) return 1073741824;
      return static_cast<int>(f);
    };
    return {axis(p.x(), origin.x()), axis(p.y(), origin.y())};
  }
  /// The cell holding `p`, or nothing when `p` is outside the grid.
  [[nodiscard]] std::optional<Cell> worldToCell(const Vec2& p) const {
    const Cell c = cellOf(p);
    if (!contains(c)) return std::nullopt;
    return c;
  }
  /// The centre of cell `c`, m.
  [[nodiscard]] Vec2 cellCenter(Cell c) const {
    return origin + Vec2((c.x + 0.5) * resolution, (c.y + 0.5) * resolution);
  }
  [[nodiscard]] CellBounds all() const { return {0, 0, width - 1, height - 1}; }
  /// `b` clipped to the grid.
  [[nodiscard]] CellBounds clip(const CellBounds& b) const { return b.intersection(all()); }
  /// The cells whose squares meet the world box [lo, hi], clipped to the grid.
  [[nodiscard]] CellBounds boundsOf(const Vec2& lo, const Vec2& hi) const {
    const Cell a = cellOf(lo), b = cellOf(hi);
    return clip({a.x, a.y, b.x, b.y});
  }
  /// Radius `r` metres as a whole number of cells, rounded up.
  [[nodiscard]] int cellsFor(double r) const { return static_cast<int>(std::ceil(r / resolution - 1e-9)); }
};

/// Calls f(cell) for every cell a straight segment from `a` to `b` passes through, in order
/// from a's cell to b's cell (grid traversal after Amanatides & Woo 1987), including cells
/// outside the grid (callers check). A segment through a cell corner visits one of the two
/// side cells as well, so the visited cells are 4-connected.
template <class F>
void forEachCellOnSegment(const GridGeometry& g, const Vec2& a, const Vec2& b, F&& f) {
  Cell c = g.cellOf(a);
  const Cell end = g.cellOf(b);
  const Vec2 d = b - a;
  const int step_x = d.x() > 0 ? 1 : (d.x() < 0 ? -1 : 0);
  const int step_y = d.y() > 0 ? 1 : (d.y() < 0 ? -1 : 0);
  constexpr double inf = std::numeric_limits<double>::infinity();
  const Vec2 rel = (a - g.origin) / g.resolution;  // in cells
  const double next_x = step_x > 0 ? c.x + 1.0 : c.x;
  const double next_y = step_y > 0 ? c.y + 1.0 : c.y;
  const double dx = d.x() / g.resolution, dy = d.y() / g.resolution;
  double t_max_x = step_x != 0 ? (next_x - rel.x()) / dx : inf;
  double t_max_y = step_y != 0 ? (next_y - rel.y()) / dy : inf;
  const double t_delta_x = step_x != 0 ? std::abs(1.0 / dx) : inf;
  const double t_delta_y = step_y != 0 ? std::abs(1.0 / dy) : inf;
  const long long budget = std::llabs(static_cast<long long>(end.x) - c.x) + std::llabs(static_cast<long long>(end.y) - c.y);
  for (long long i = 0;; ++i) {
    f(c);
    if (c == end || i >= budget) break;
    if (t_max_x < t_max_y) {
      c.x += step_x;
      t_max_x += t_delta_x;
    } else {
      c.y += step_y;
      t_max_y += t_delta_y;
    }
  }
}

/// Calls f(cell) for every grid cell whose centre lies inside `polygon` (even-odd rule).
template <class F>
void forEachCellInPolygon(const GridGeometry& g, std::span<const Vec2> polygon, F&& f) {
  if (polygon.size() < 3) return;
  Vec2 lo = polygon[0], hi = polygon[0];
  for (const Vec2& v : polygon) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
  const CellBounds box = g.boundsOf(lo, hi);
  for (int y = box.min_y; y <= box.max_y; ++y)
    for (int x = box.min_x; x <= box.max_x; ++x)
      if (containsPoint(polygon, g.cellCenter({x, y}))) f(Cell{x, y});
}

/// Exact squared Euclidean distance transform in cell units (Felzenszwalb & Huttenlocher
/// 2012): for each cell, the squared distance between its centre and the nearest cell centre
/// where `is_source` holds, capped at `cap` (also the value where no source exists).
template <class IsSource>
std::vector<std::int32_t> squaredDistanceTransform(int width, int height, IsSource&& is_source, std::int32_t cap) {
  const auto w = static_cast<std::size_t>(width), h = static_cast<std::size_t>(height);
  std::vector<std::int64_t> col(w * h);
  const std::int64_t big = std::int64_t{cap} + 1;
  // Pass 1: along columns, 1D distance to the nearest source (two sweeps).
  for (std::size_t x = 0; x < w; ++x) {
    std::int64_t last = -1;
    for (std::size_t y = 0; y < h; ++y) {
      if (is_source(y * w + x)) last = static_cast<std::int64_t>(y);
      col[y * w + x] = last < 0 ? big : static_cast<std::int64_t>(y) - last;
    }
    last = -1;
    for (std::size_t y = h; y-- > 0;) {
      if (is_source(y * w + x)) last = static_cast<std::int64_t>(y);
      if (last >= 0) col[y * w + x] = std::min(col[y * w + x], last - static_cast<std::int64_t>(y));
    }
  }
  // Pass 2: along rows, the lower envelope of parabolas f(q) + (x − q)².
  std::vector<std::int32_t> out(w * h);
  std::vector<std::int64_t> f(w), v(w);
  std::vector<double> z(w + 1);
  for (std::size_t y = 0; y < h; ++y) {
    for (std::size_t x = 0; x < w; ++x) {
      const std::int64_t c = col[y * w + x];
      f[x] = c >= big ? big * big : c * c;
    }
    std::size_t k = 0;
    v[0] = 0;
    z[0] = -std::numeric_limits<double>::infinity();
    z[1] = std::numeric_limits<double>::infinity();
    auto intersect = [&](std::size_t q, std::size_t kk) {
      const auto qi = static_cast<std::int64_t>(q), vk = v[kk];
      return (static_cast<double>(f[q] + qi * qi) - static_cast<double>(f[static_cast<std::size_t>(vk)] + vk * vk)) /
             (2.0 * static_cast<double>(qi - vk));
    };
    for (std::size_t q = 1; q < w; ++q) {
      double s = intersect(q, k);
      while (s <= z[k]) s = intersect(q, --k);  // z[0] = −inf stops it at k = 0
      ++k;
      v[k] = static_cast<std::int64_t>(q);
      z[k] = s;
      z[k + 1] = std::numeric_limits<double>::infinity();
    }
    k = 0;
    for (std::size_t x = 0; x < w; ++x) {
      while (z[k + 1] < static_cast<double>(x)) ++k;
      const std::int64_t dx = static_cast<std::int64_t>(x) - v[k];
      const std::int64_t d2 = dx * dx + f[static_cast<std::size_t>(v[k])];
      out[y * w + x] = static_cast<std::int32_t>(std::min<std::int64_t>(d2, cap));
    }
  }
  return out;
}

}  // namespace lisn

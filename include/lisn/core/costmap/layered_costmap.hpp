// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// The master costmap and its built-in layers. The static layer (walls and objects, rasterised
/// once), the LiDAR obstacle layer (mark and clear) and their inflation are members of
/// LayeredCostmap rather than layer objects of their own: they share its per-cell
/// bookkeeping (the lethal cells' slots, the touched cells of a scan, the inflation stamp)
/// and the obstacle layer's clearing reads the static grid; apart they would copy it every
/// scan. The social and region layers, and any user SemanticLayer, join by maximum.

#include "lisn/core/costmap/region_layer.hpp"
#include "lisn/core/costmap/social_layer.hpp"
#include "lisn/core/error.hpp"
#include "lisn/core/grid.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <sstream>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

namespace lisn {

/// Inflation: cost as a function of the distance d from the nearest lethal cell (between
/// cell centres): 254 at d = 0; 253 for d ≤ inscribed_radius; (252·e^{−k·(d − inscribed)})
/// truncated, for d ≤ inflation_radius; 0 beyond (Nav2's formula).
struct InflationParams {
  double inscribed_radius = 0.33;  ///< m: the robot's radius
  double inflation_radius = 1.0;   ///< m: ≥ inscribed_radius
  double cost_scaling_factor = 3.0;  ///< 1/m
};

/// Tunables of the LiDAR obstacle layer (Nav2's names).
struct ObstacleParams {
  double obstacle_max_range = 5.0;  ///< m: returns beyond it are not marked
  double raytrace_max_range = 6.0;  ///< m: beams clear cells up to it
};

/// A scene's static geometry for the static layer.
struct StaticGeometry {
  std::vector<std::pair<Vec2, Vec2>> segments;  ///< walls, m
  std::vector<std::vector<Vec2>> polygons;      ///< filled objects (desks, shelves), m
};


/// What one LayeredCostmap::update() did.
struct CostmapUpdateStats {
  std::size_t boxes = 0;  ///< master boxes recomputed
  std::size_t cells = 0;  ///< master cells recomputed
};

/// The master costmap and its layers.
class LayeredCostmap {
 public:
  /// Throws lisn::Error for a bad geometry or inflation parameters.
  LayeredCostmap(const GridGeometry& g, const StaticGeometry& scene, InflationParams inflation = {},
                 ObstacleParams obstacle = {})
      : g_(checked(g)), inflation_(inflation), obstacle_params_(obstacle), social_(g_), regions_(g_) {
    if (!(inflation.inscribed_radius >= 0.0 && inflation.inflation_radius >= inflation.inscribed_radius &&
          inflation.cost_scaling_factor >= 0.0))
      throw Error("inflation needs 0 <= inscribed_radius <= inflation_radius and cost_scaling_factor >= 0");
    const std::size_t n = g_.cellCount();
    static_.assign(n, cost::kFree);
    obstacle_.assign(n, cost::kFree);
    dynamic_inflation_.assign(n, cost::kFree);
    master_.assign(n, cost::kFree);
    stamp_.assign(n, 0);
    lethal_slot_.assign(n, -1);
    // The LiDAR marks at once: reserved, so that a crowded scene does not grow the list mid-episode.
    lethal_cells_.reserve(std::min<std::size_t>(n, std::size_t{1} << 14));
    inflation_radius_cells_ = g_.cellsFor(inflation_.inflation_radius);
    const int r = inflation_radius_cells_;
    inflation_table_.resize(static_cast<std::size_t>(2 * r * r + 1));
    for (std::size_t k = 0; k < inflation_table_.size(); ++k)
      inflation_table_[k] = inflationCost(std::sqrt(static_cast<double>(k)) * g_.resolution);
    inflation_stamp_ = OffsetStamp(r, inflation_table_);
    rasteriseStatic(scene);
    std::copy(static_.begin(), static_.end(), master_.begin());
  }

  [[nodiscard]] const GridGeometry& geometry() const { return g_; }
  [[nodiscard]] const InflationParams& inflationParams() const { return inflation_; }
  SocialLayer& social() { return social_; }
  RegionLayer& regions() { return regions_; }
  [[nodiscard]] const SocialLayer& social() const { return social_; }
  [[nodiscard]] const RegionLayer& regions() const { return regions_; }
  /// Adds a user layer (combined by max like the others).
  void addLayer(std::unique_ptr<SemanticLayer> layer) {
    custom_.push_back(std::move(layer));
    pending_.add(g_.all());
  }

  /// Feeds one LiDAR scan: `points` are beam end points (map frame) from `origin`; a point
  /// at or beyond `sensor_range` (m) is a beam that hit nothing. Each beam clears the cells
  /// it crosses (up to raytrace_max_range), then returns within obstacle_max_range are marked
  /// lethal — all clearing first, so one beam never erases another's return. Cells of the
  /// static layer are never marked (they are lethal already).
  void updateScan(const Vec2& origin, std::span<const Vec2> points, double sensor_range) {
    updateScan(origin, points, sensor_range, [](std::size_t) { return true; });
  }
  /// As above, but return k is marked only when `mark(k)`; one that is not still clears the
  /// cells before it. (The navigator's tracked people: they are in the social layer, and a
  /// person standing in a doorway must not close it to the planner.)
  template <class MarkReturn>
  void updateScan(const Vec2& origin, std::span<const Vec2> points, double sensor_range, MarkReturn&& mark) {
    ++generation_;
    touched_.clear();
    const double hit_limit = sensor_range - 1e-6;
    markBeamsNearMarks(origin);
    for (const Vec2& p : points) {
      const Vec2 d = p - origin;
      const double len = d.norm();
      if (!std::isfinite(len) || len <= 0.0) continue;
      const bool hit = len < hit_limit;
      const double clear_len = std::min(len, obstacle_params_.raytrace_max_range);
      // Clearing changes only marked cells: a beam that passes near none is skipped (the
      // cells it would visit are all free already, so the layer ends the same as walking it;
      // the order of its changes, which may differ, decides nothing).
      const int bin = MarkBins::of(pseudoAngle(d));
      if (near_marks_.empty() && !(bin_near_[static_cast<std::size_t>(bin)] <= clear_len)) continue;
      const Vec2 end = origin + d * (clear_len / len);
      const Cell hit_cell = g_.cellOf(p);
      // Which of the marks near this beam its walk would visit, decided by where the segment
      // crosses their squares; only a crossing within a hair of a cell corner, where the
      // walk's rounding decides, falls back to the walk itself.
      if (clearByCrossing(origin, end, bin, hit, hit_cell)) continue;
      forEachCellOnSegment(g_, origin, end, [&](Cell c) {
        if (!g_.contains(c) || (hit && c == hit_cell)) return;
        setObstacle(g_.index(c), cost::kFree);
      });
    }
    for (std::size_t k = 0; k < points.size(); ++k) {
      const Vec2& p = points[k];
      const double len = (p - origin).norm();
      if (!std::isfinite(len) || len >= hit_limit || len > obstacle_params_.obstacle_max_range || !mark(k)) continue;
      const auto c = g_.worldToCell(p);
      if (!c || static_[g_.index(*c)] == cost::kLethal) continue;
      setObstacle(g_.index(*c), cost::kLethal);
    }
    // A changed cell changes the inflation up to inflation_radius around it.
    for (const Touched& t : touched_)
      if (obstacle_[t.index] != t.before)
        obstacle_dirty_.add(g_.clip(CellBounds::around(g_.cellAt(t.index), inflation_radius_cells_)));
  }
  /// Removes every LiDAR mark.
  void clearObstacles() {
    for (std::size_t i = 0; i < obstacle_.size(); ++i)
      if (obstacle_[i] != cost::kFree)
        obstacle_dirty_.add(g_.clip(CellBounds::around(g_.cellAt(i), inflation_radius_cells_)));
    std::fill(obstacle_.begin(), obstacle_.end(), cost::kFree);
    std::fill(lethal_slot_.begin(), lethal_slot_.end(), -1);
    lethal_cells_.clear();
  }

  /// Recomputes the master grid where any layer changed.
  CostmapUpdateStats update() {
    DirtyBoxes& boxes = pending_;
    for (const CellBounds& b : obstacle_dirty_.boxes()) {  // already grown by the inflation radius
      refreshDynamicInflation(b);
      boxes.add(b);
    }
    obstacle_dirty_.clear();
    social_.takeDirty(boxes);
    regions_.takeDirty(boxes);
    for (auto& layer : custom_) layer->takeDirty(boxes);
    boxes.sort();
    CostmapUpdateStats stats;
    for (const CellBounds& box : boxes.boxes()) {
      const CellBounds b = g_.clip(box);
      if (b.empty()) continue;
      const auto run = static_cast<std::size_t>(b.max_x - b.min_x + 1);
      for (int y = b.min_y; y <= b.max_y; ++y) {
        const std::size_t row = g_.index({b.min_x, y});
        std::uint8_t* out = master_.data() + row;
        const std::uint8_t *st = static_.data() + row, *ob = obstacle_.data() + row, *dyn = dynamic_inflation_.data() + row;
        for (std::size_t i = 0; i < run; ++i) out[i] = std::max(std::max(st[i], ob[i]), dyn[i]);
      }
      social_.maxInto(master_, g_, b);
      regions_.maxInto(master_, g_, b);
      for (const auto& layer : custom_) layer->maxInto(master_, g_, b);
      ++stats.boxes;
      stats.cells += static_cast<std::size_t>(b.area());
    }
    boxes.clear();
    ++revision_;
    return stats;
  }

  /// The master cost of a cell; kLethal outside the grid (the robot may not leave the map).
  [[nodiscard]] std::uint8_t cost(Cell c) const { return g_.contains(c) ? master_[g_.index(c)] : cost::kLethal; }
  [[nodiscard]] std::uint8_t costAt(const Vec2& p) const { return cost(g_.cellOf(p)); }
  [[nodiscard]] std::span<const std::uint8_t> master() const { return master_; }
  /// Counts update() calls: a planner can tell whether the map moved on.
  [[nodiscard]] std::uint64_t revision() const { return revision_; }

  /// Each layer's own cost at a cell, for tests and views.
  [[nodiscard]] std::uint8_t staticCost(Cell c) const { return g_.contains(c) ? static_[g_.index(c)] : 0; }
  [[nodiscard]] std::uint8_t obstacleCost(Cell c) const { return g_.contains(c) ? obstacle_[g_.index(c)] : 0; }
  [[nodiscard]] std::uint8_t dynamicInflationCost(Cell c) const {
    return g_.contains(c) ? dynamic_inflation_[g_.index(c)] : 0;
  }
  /// The inflation formula at distance d (m) from a lethal cell.
  [[nodiscard]] std::uint8_t inflationCost(double d) const {
    if (d <= 0.0) return cost::kLethal;
    if (d <= inflation_.inscribed_radius) return cost::kInscribed;
    if (d > inflation_.inflation_radius) return cost::kFree;
    const double factor = std::exp(-inflation_.cost_scaling_factor * (d - inflation_.inscribed_radius));
    return static_cast<std::uint8_t>(static_cast<double>(cost::kMaxNonLethal) * factor);  // truncation, as Nav2
  }

 private:
  struct Touched {
    std::size_t index;
    std::uint8_t before;
  };

  static const GridGeometry& checked(const GridGeometry& g) {
    if (!(g.resolution > 0.0) || !std::isfinite(g.resolution) || g.width <= 0 || g.height <= 0 || !allFinite(g.origin))
      throw Error("costmap geometry needs resolution > 0 and width, height >= 1");
    if (g.cellCount() > (std::size_t{1} << 28)) throw Error("costmap larger than 2^28 cells");
    return g;
  }

  void rasteriseStatic(const StaticGeometry& scene) {
    auto mark = [&](Cell c) {
      if (g_.contains(c)) static_[g_.index(c)] = cost::kLethal;
    };
    for (const auto& [a, b] : scene.segments) forEachCellOnSegment(g_, a, b, mark);
    for (const auto& poly : scene.polygons) {
      forEachCellInPolygon(g_, poly, mark);
      for (std::size_t i = 0; i < poly.size(); ++i) forEachCellOnSegment(g_, poly[i], poly[(i + 1) % poly.size()], mark);
    }
    // Static inflation once, from an exact distance transform (cost is a function of d only).
    const std::int32_t cap = static_cast<std::int32_t>(inflation_table_.size());
    const auto d2 = squaredDistanceTransform(
        g_.width, g_.height, [&](std::size_t i) { return static_[i] == cost::kLethal; }, cap);
    for (std::size_t i = 0; i < static_.size(); ++i)
      if (d2[i] < cap) static_[i] = std::max(static_[i], inflation_table_[static_cast<std::size_t>(d2[i])]);
  }

  void setObstacle(std::size_t i, std::uint8_t value) {
    if (obstacle_[i] == value) return;
    if (stamp_[i] != generation_) {
      stamp_[i] = generation_;
      touched_.push_back({i, obstacle_[i]});
    }
    obstacle_[i] = value;
    if (value == cost::kLethal) {
      lethal_slot_[i] = static_cast<std::int32_t>(lethal_cells_.size());
      lethal_cells_.push_back(static_cast<std::uint32_t>(i));
    } else if (lethal_slot_[i] >= 0) {  // swap-remove from the list of LiDAR-lethal cells
      const auto slot = static_cast<std::size_t>(lethal_slot_[i]);
      const std::uint32_t last = lethal_cells_.back();
      lethal_cells_[slot] = last;
      lethal_slot_[last] = static_cast<std::int32_t>(slot);
      lethal_cells_.pop_back();
      lethal_slot_[i] = -1;
    }
  }

  // Which beam directions pass near a LiDAR mark, and from how far on: every mark's square,
  // padded by a hundredth of a cell (a walk visits only cells whose closed square its segment
  // touches, up to rounding near 1e-12 cells: at a corner it may visit a side cell that the
  // segment meets only at that corner), as an interval of angle bins seen from the origin,
  // one bin of slack on each side, with the square's nearest distance less the padding. A
  // square within a cell of the origin spans no well-conditioned interval: such marks are
  // listed apart, for every beam to test.
  void markBeamsNearMarks(const Vec2& origin) {
    near_marks_.clear();
    bin_near_.assign(MarkBins::kCount, std::numeric_limits<double>::infinity());
    mark_bins_.clear();
    const double res = g_.resolution;
    for (const std::uint32_t li : lethal_cells_) {
      const Cell c = g_.cellAt(li);
      const double pad = 0.01 * res;
      const Vec2 lo = g_.origin + Vec2(c.x * res - pad, c.y * res - pad), hi = lo + Vec2(res + 2 * pad, res + 2 * pad);
      const Vec2 nearest = origin.cwiseMax(lo).cwiseMin(hi);
      const double dist = (nearest - origin).norm();
      if (dist < res) {
        near_marks_.push_back(c);
        continue;
      }
      // Beyond every beam's clearing length: no walk can reach its cell (left-behind marks).
      if (dist > obstacle_params_.raytrace_max_range) continue;
      // The bins it covers, one of slack on each side.
      const DirectionSpan dir = directionSpan(lo, hi, origin);
      const auto [first, more] = MarkBins::binsOf(dir);
      for (int k = 0; k <= more; ++k) {
        double& near = bin_near_[static_cast<std::size_t>(MarkBins::wrap(first + k))];
        near = std::min(near, dist - pad);
      }
      mark_bins_.add(c, dir);
    }
    mark_bins_.build();
  }

  // Clears the marks in `bin`, and those next to the origin, that forEachCellOnSegment(origin,
  // end) would visit (not the hit cell), deciding each from the segment's crossing of its
  // square in the walk's own cell coordinates. Returns false, having changed nothing, when any
  // decision is within a hair (1e-9 of the segment) of a cell corner or of an end: there the
  // walk's rounding decides.
  bool clearByCrossing(const Vec2& origin, const Vec2& end, int bin, bool hit, Cell hit_cell) {
    constexpr double kHair = 1e-9;
    const Vec2 d = end - origin;
    const Vec2 rel = (origin - g_.origin) / g_.resolution;  // as forEachCellOnSegment computes them
    const double dx = d.x() / g_.resolution, dy = d.y() / g_.resolution;
    if (std::abs(dx) < 1e-6 || std::abs(dy) < 1e-6) return false;
    const double inv_dx = 1.0 / dx, inv_dy = 1.0 / dy;
    const Cell start = g_.cellOf(origin), last = g_.cellOf(end);
    // The walk ends in `last`; the line's own end must agree, or rounding decides.
    if (std::floor(rel.x() + dx) != last.x || std::floor(rel.y() + dy) != last.y) return false;
    to_clear_.clear();
    const std::span<const Cell> row = mark_bins_.row(bin);
    const std::size_t binned = row.size();
    for (std::size_t k = 0; k < binned + near_marks_.size(); ++k) {  // the bin's marks, then the near ones
      const Cell c = k < binned ? row[k] : near_marks_[k - binned];
      if (hit && c == hit_cell) continue;
      bool visited;
      if (c == start || c == last) {
        visited = true;
      } else {
        // By reciprocals: within an ulp or two of the quotients, far inside kHair.
        double tx0 = (c.x - rel.x()) * inv_dx, tx1 = (c.x + 1 - rel.x()) * inv_dx;
        double ty0 = (c.y - rel.y()) * inv_dy, ty1 = (c.y + 1 - rel.y()) * inv_dy;
        if (tx0 > tx1) std::swap(tx0, tx1);
        if (ty0 > ty1) std::swap(ty0, ty1);
        const double enter = std::max(tx0, ty0), exit = std::min(tx1, ty1);
        const double lo = std::max(enter, 0.0), hi = std::min(exit, 1.0);
        if (hi - lo > kHair && std::abs(exit - enter) > kHair) visited = true;
        else if (hi - lo < -kHair || exit - enter < -kHair) visited = false;
        else return false;  // a corner or an end: the walk decides
        if (visited && (std::abs(enter) < kHair || std::abs(enter - 1.0) < kHair || std::abs(exit - 1.0) < kHair)) return false;
      }
      if (visited) to_clear_.push_back(g_.index(c));
    }
    for (const std::size_t i : to_clear_) setObstacle(i, cost::kFree);
    return true;
  }
  // Inflation of LiDAR-lethal cells inside `box`: cleared, then stamped by max from every
  // LiDAR-lethal cell within reach (order-independent, so the list's order does not matter).
  void refreshDynamicInflation(const CellBounds& box) {
    for (int y = box.min_y; y <= box.max_y; ++y)
      std::fill_n(dynamic_inflation_.begin() + static_cast<std::ptrdiff_t>(g_.index({box.min_x, y})),
                  box.max_x - box.min_x + 1, cost::kFree);
    for (const std::uint32_t li : lethal_cells_) inflation_stamp_.maxInto(dynamic_inflation_, g_, g_.cellAt(li), box);
  }

  GridGeometry g_;
  InflationParams inflation_;
  ObstacleParams obstacle_params_;
  std::vector<std::uint8_t> static_, obstacle_, dynamic_inflation_, master_;
  std::vector<std::uint8_t> inflation_table_;  // by squared cell distance
  OffsetStamp inflation_stamp_;                // the same, by cell offset
  int inflation_radius_cells_ = 0;
  std::vector<std::uint32_t> stamp_;
  std::uint32_t generation_ = 0;
  std::vector<Touched> touched_;
  std::vector<std::uint32_t> lethal_cells_;
  std::vector<double> bin_near_;  // per angle bin: the nearest approach of its marks' squares, m
  using MarkBins = AngleBins<Cell>;  // each bin's marks (cells, so that no index is divided per test)
  MarkBins mark_bins_;
  std::vector<Cell> near_marks_;  // marks next to the scan's origin, in no bin
  std::vector<std::size_t> to_clear_;
  std::vector<std::int32_t> lethal_slot_;
  DirtyBoxes obstacle_dirty_, pending_;
  SocialLayer social_;
  RegionLayer regions_;
  std::vector<std::unique_ptr<SemanticLayer>> custom_;
  std::uint64_t revision_ = 0;
};

}  // namespace lisn

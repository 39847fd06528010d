// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// The region layer: semantic polygons to avoid (their cells get a cost) or to prefer (cells
/// outside every preferred polygon get one).

#include "lisn/core/costmap/layer.hpp"
#include "lisn/core/costmap/region_mode.hpp"
#include "lisn/core/error.hpp"
#include "lisn/core/polygon.hpp"

#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

namespace lisn {


/// A semantic polygon marked by the slow loop ("Patient Room 3", "yellow-line zone 2").
struct RegionMark {
  int id = 0;
  std::string label;
  std::vector<Vec2> polygon;
  RegionMode mode = RegionMode::kAvoid;
  std::uint8_t cost = cost::kLethal;  ///< typical: 254 for avoid, 50–150 for prefer
  /// kAvoid: cells whose centre is within this of the polygon, outside it, get
  /// min(cost, inscribed) — the robot's radius, so that the planner keeps its body out too.
  double keep_out_m = 0.0;
};

class RegionLayer final : public SemanticLayer {
 public:
  explicit RegionLayer(const GridGeometry& g) : g_(g), grid_(g.cellCount(), cost::kFree) {}

  /// Adds the mark or replaces the one with its id; throws lisn::Error for a
  /// degenerate polygon (naming the label and why).
  void setMark(RegionMark mark) {
    if (std::string problem = polygonProblem(mark.polygon); !problem.empty())
      throw Error("region '" + mark.label + "': " + problem);
    auto it = std::lower_bound(marks_.begin(), marks_.end(), mark.id, [](const RegionMark& m, int id) { return m.id < id; });
    if (it != marks_.end() && it->id == mark.id) *it = std::move(mark);
    else marks_.insert(it, std::move(mark));
    changed_ = true;
  }
  bool removeMark(int id) {
    auto it = std::find_if(marks_.begin(), marks_.end(), [id](const RegionMark& m) { return m.id == id; });
    if (it == marks_.end()) return false;
    marks_.erase(it);
    changed_ = true;
    return true;
  }
  void clear() {
    if (!marks_.empty()) changed_ = true;
    marks_.clear();
  }
  [[nodiscard]] std::span<const RegionMark> marks() const { return marks_; }
  [[nodiscard]] std::uint8_t cost(Cell c) const { return g_.contains(c) ? grid_[g_.index(c)] : cost::kFree; }

  // Marks change rarely (the slow loop), so a change recomputes the whole layer.
  void takeDirty(DirtyBoxes& out) override {
    if (!changed_) return;
    changed_ = false;
    std::fill(grid_.begin(), grid_.end(), cost::kFree);
    std::uint8_t outside_cost = cost::kFree;
    std::vector<std::uint8_t> inside_preferred;
    for (const RegionMark& m : marks_) {
      if (m.mode == RegionMode::kAvoid) {
        forEachCellInPolygon(g_, m.polygon, [&](Cell c) {
          std::uint8_t& v = grid_[g_.index(c)];
          v = std::max(v, m.cost);
        });
        if (m.keep_out_m > 0.0) markKeepOut(m);
      } else {
        if (inside_preferred.empty()) inside_preferred.assign(g_.cellCount(), 0);
        outside_cost = std::max(outside_cost, m.cost);
        forEachCellInPolygon(g_, m.polygon, [&](Cell c) { inside_preferred[g_.index(c)] = 1; });
      }
    }
    if (!inside_preferred.empty())
      for (std::size_t i = 0; i < grid_.size(); ++i)
        if (!inside_preferred[i]) grid_[i] = std::max(grid_[i], outside_cost);
    out.add(g_.all());
  }
  void maxInto(std::span<std::uint8_t> master, const GridGeometry& g, const CellBounds& box) const override {
    maxGridInto(master, grid_, g, box);
  }

 private:
  // The ring of cells within keep_out_m outside an avoided polygon.
  void markKeepOut(const RegionMark& m) {
    Vec2 lo = m.polygon[0], hi = m.polygon[0];
    for (const Vec2& v : m.polygon) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
    const Vec2 pad = Vec2::Constant(m.keep_out_m);
    const CellBounds box = g_.clip(g_.boundsOf(lo - pad, hi + pad));
    const std::uint8_t ring = std::min(m.cost, cost::kInscribed);
    for (int y = box.min_y; y <= box.max_y; ++y)
      for (int x = box.min_x; x <= box.max_x; ++x) {
        const Vec2 p = g_.cellCenter({x, y});
        if (distanceToBoundary(m.polygon, p) > m.keep_out_m) continue;
        std::uint8_t& v = grid_[g_.index({x, y})];
        v = std::max(v, ring);
      }
  }

  GridGeometry g_;
  std::vector<std::uint8_t> grid_;
  std::vector<RegionMark> marks_;  // sorted by id
  bool changed_ = false;
};

}  // namespace lisn

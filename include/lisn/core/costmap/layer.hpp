// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// What every layer shares: the boxes of cells it changed, the max-join into the master grid,
/// the offset stamp, and the interface of a semantic layer (implement it to add your own).

#include "lisn/core/costmap/cost_values.hpp"
#include "lisn/core/grid.hpp"

#include <algorithm>
#include <cstdint>
#include <span>
#include <vector>

namespace lisn {

/// A list of changed cell boxes; boxes that overlap (or nearly touch) are merged, so a
/// cluster of changes becomes one box and distant changes stay separate.
class DirtyBoxes {
 public:
  void add(const CellBounds& b) {
    if (b.empty()) return;
    CellBounds box = b;
    for (bool merged = true; merged;) {  // merging can make the box meet others
      merged = false;
      for (std::size_t i = 0; i < boxes_.size(); ++i) {
        if (boxes_[i].grown(kMergeGap).intersects(box)) {
          box.expand(boxes_[i]);
          boxes_[i] = boxes_.back();
          boxes_.pop_back();
          merged = true;
          break;
        }
      }
    }
    boxes_.push_back(box);
  }
  void clear() { boxes_.clear(); }
  [[nodiscard]] bool empty() const { return boxes_.empty(); }
  [[nodiscard]] std::span<const CellBounds> boxes() const { return boxes_; }
  /// Boxes in a canonical order (for determinism of anything that iterates them).
  void sort() {
    std::sort(boxes_.begin(), boxes_.end(), [](const CellBounds& a, const CellBounds& b) {
      return std::tie(a.min_y, a.min_x, a.max_y, a.max_x) < std::tie(b.min_y, b.min_x, b.max_y, b.max_x);
    });
  }

 private:
  static constexpr int kMergeGap = 2;
  std::vector<CellBounds> boxes_;
};

/// master = max(master, layer) over `box` (clipped): how every grid layer joins the master.
inline void maxGridInto(std::span<std::uint8_t> master, std::span<const std::uint8_t> layer, const GridGeometry& g,
                        const CellBounds& box) {
  const CellBounds b = g.clip(box);
  if (b.empty()) return;
  const auto run = static_cast<std::size_t>(b.max_x - b.min_x + 1);
  for (int y = b.min_y; y <= b.max_y; ++y) {
    const std::size_t row = g.index({b.min_x, y});
    std::uint8_t* out = master.data() + row;
    const std::uint8_t* in = layer.data() + row;
    for (std::size_t i = 0; i < run; ++i) out[i] = std::max(out[i], in[i]);
  }
}

/// A square stamp of costs by cell offset, made from a table indexed by the squared offset
/// dx² + dy² (0 past the table's end), and applied by maximum. Rows are contiguous, so
/// applying it is a byte-wise max over runs of cells (which the compiler vectorises).
class OffsetStamp {
 public:
  OffsetStamp() = default;
  OffsetStamp(int radius, std::span<const std::uint8_t> by_squared_offset)
      : radius_(radius), side_(2 * radius + 1), costs_(static_cast<std::size_t>(side_) * static_cast<std::size_t>(side_), 0) {
    for (int dy = -radius; dy <= radius; ++dy)
      for (int dx = -radius; dx <= radius; ++dx) {
        const auto k = static_cast<std::size_t>(dx * dx + dy * dy);
        if (k < by_squared_offset.size()) costs_[offset(dx, dy)] = by_squared_offset[k];
      }
  }
  [[nodiscard]] int radius() const { return radius_; }
  /// grid = max(grid, the stamp centred on `centre`) over the cells of `box`, which must lie
  /// in the grid.
  void maxInto(std::span<std::uint8_t> grid, const GridGeometry& g, Cell centre, const CellBounds& box) const {
    const CellBounds o = CellBounds::around(centre, radius_).intersection(box);
    if (o.empty()) return;
    const auto run = static_cast<std::size_t>(o.max_x - o.min_x + 1);
    for (int y = o.min_y; y <= o.max_y; ++y) {
      std::uint8_t* out = grid.data() + g.index({o.min_x, y});
      const std::uint8_t* in = costs_.data() + offset(o.min_x - centre.x, y - centre.y);
      for (std::size_t i = 0; i < run; ++i) out[i] = std::max(out[i], in[i]);
    }
  }

 private:
  [[nodiscard]] std::size_t offset(int dx, int dy) const {
    return static_cast<std::size_t>(dy + radius_) * static_cast<std::size_t>(side_) + static_cast<std::size_t>(dx + radius_);
  }
  int radius_ = 0, side_ = 1;
  std::vector<std::uint8_t> costs_ = {0};
};

/// A layer that contributes to the master by maximum. Implement it to add your own.
class SemanticLayer {
 public:
  virtual ~SemanticLayer() = default;
  /// Adds the boxes that changed since the last call (then forgets them).
  virtual void takeDirty(DirtyBoxes& out) = 0;
  /// Raises `master` to this layer's cost in `box` (clipped to the grid): master = max(master, mine).
  virtual void maxInto(std::span<std::uint8_t> master, const GridGeometry& g, const CellBounds& box) const = 0;
};

}  // namespace lisn

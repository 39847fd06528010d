// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// The social layer: entities on tracked people or objects, cost round(C·e^{−λd}) within R,
/// and the follow entity's band costs; SocialEntityLimits, the ranges every entity is held to.

#include "lisn/core/costmap/layer.hpp"
#include "lisn/core/costmap/social_entity_limits.hpp"
#include "lisn/core/error.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

namespace lisn {


/// A social-costmap entity: a tracked person or object the slow loop marked.
struct SocialEntity {
  int id = 0;                    ///< stable id (the tracked instance); one entity per id
  Vec2 position = Vec2::Zero();  ///< m, updated by the fast loop every tick
  double cost_value = 254.0;     ///< C_base ∈ [0, 254]
  double inflation_radius = 1.0; ///< R ∈ [0, 5] m
  double decay_rate = 2.7685;    ///< λ ∈ [0, 5] 1/m
  /// When set, the follow target's band (the paper): `inner_cost` for d < d_min, `band_cost`
  /// in [d_min, d_max], `outer_cost` in (d_max, R]. cost_value and decay_rate are then unused.
  struct Band {
    double d_min = 1.5, d_max = 2.5;  ///< m
    double inner_cost = 200.0, band_cost = 40.0, outer_cost = 10.0;  ///< each in [0, 254]
  };
  std::optional<Band> band{};
};

/// Why `e` is not a valid entity, or an empty string.
inline std::string socialEntityProblem(const SocialEntity& e) {
  using L = SocialEntityLimits;
  auto range = [](double hi, const char* unit) {
    std::ostringstream r;
    r << "[0, " << hi << "]" << unit;
    return r.str();
  };
  auto bad = [](const char* what, double v, const std::string& expected) {
    return std::string("social entity ") + what + " = " + std::to_string(v) + " is out of range: expected " + expected;
  };
  if (!allFinite(e.position)) return "social entity position is not finite";
  if (!(e.cost_value >= 0.0 && e.cost_value <= L::kMaxCost)) return bad("cost_value", e.cost_value, range(L::kMaxCost, ""));
  if (!(e.inflation_radius >= 0.0 && e.inflation_radius <= L::kMaxInflationRadius))
    return bad("inflation_radius", e.inflation_radius, range(L::kMaxInflationRadius, " m"));
  if (!(e.decay_rate >= 0.0 && e.decay_rate <= L::kMaxDecayRate)) return bad("decay_rate", e.decay_rate, range(L::kMaxDecayRate, " 1/m"));
  if (e.band) {
    const auto& b = *e.band;
    if (!(b.d_min >= 0.0 && b.d_max >= b.d_min && b.d_max <= L::kMaxBandDistance)) {
      std::ostringstream why;
      why << "social entity band needs 0 <= d_min <= d_max <= " << L::kMaxBandDistance << " m";
      return why.str();
    }
    for (double c : {b.inner_cost, b.band_cost, b.outer_cost})
      if (!(c >= 0.0 && c <= L::kMaxCost)) return bad("band cost", c, range(L::kMaxCost, ""));
  }
  return {};
}

/// The social layer. Entity positions are taken at their cell's centre (error ≤ res/√2),
/// so that an entity's cost stamp is a table lookup by integer cell offset, exact and cheap.
class SocialLayer final : public SemanticLayer {
 public:
  explicit SocialLayer(const GridGeometry& g) : g_(g), grid_(g.cellCount(), cost::kFree) {}

  /// Adds the entity or replaces the one with its id. Throws lisn::Error when a
  /// value is out of range (see socialEntityProblem), changing nothing.
  void setEntity(const SocialEntity& e) {
    if (std::string problem = socialEntityProblem(e); !problem.empty()) throw Error(problem);
    auto it = std::lower_bound(entities_.begin(), entities_.end(), e.id, [](const Stamp& s, int id) { return s.entity.id < id; });
    if (it != entities_.end() && it->entity.id == e.id) {
      dirty_.add(it->box);
      it->entity = e;
    } else {
      it = entities_.insert(it, Stamp{e, {}, {}, {}});
    }
    rebuildTable(*it);
    place(*it);
  }
  /// Moves entity `id` (the fast loop's per-tick update). Returns false when there is none.
  bool moveEntity(int id, const Vec2& position) {
    Stamp* s = find(id);
    if (!s || !allFinite(position)) return false;
    const Cell c = g_.cellOf(position);
    s->entity.position = position;
    if (c == s->cell) return true;  // same cell: same costs
    dirty_.add(s->box);
    place(*s);
    return true;
  }
  bool removeEntity(int id) {
    auto it = std::find_if(entities_.begin(), entities_.end(), [id](const Stamp& s) { return s.entity.id == id; });
    if (it == entities_.end()) return false;
    dirty_.add(it->box);
    entities_.erase(it);
    return true;
  }
  void clear() {
    for (const Stamp& s : entities_) dirty_.add(s.box);
    entities_.clear();
  }
  [[nodiscard]] const SocialEntity* entity(int id) const {
    const Stamp* s = const_cast<SocialLayer*>(this)->find(id);
    return s ? &s->entity : nullptr;
  }
  [[nodiscard]] std::size_t size() const { return entities_.size(); }
  /// The entity cost at distance d (m) — the formula, for tests and documentation.
  [[nodiscard]] static std::uint8_t costAtDistance(const SocialEntity& e, double d) {
    if (d > e.inflation_radius) return cost::kFree;
    double c;
    if (e.band) {
      c = d < e.band->d_min ? e.band->inner_cost : (d <= e.band->d_max ? e.band->band_cost : e.band->outer_cost);
    } else {
      c = e.cost_value * std::exp(-e.decay_rate * d);
    }
    return static_cast<std::uint8_t>(std::clamp(std::round(c), 0.0, 254.0));
  }
  /// This layer's own cost at a cell (0 outside the grid).
  [[nodiscard]] std::uint8_t cost(Cell c) const { return g_.contains(c) ? grid_[g_.index(c)] : cost::kFree; }

  void takeDirty(DirtyBoxes& out) override {
    if (dirty_.empty()) return;
    refresh();
    for (const CellBounds& b : dirty_.boxes()) out.add(b);
    dirty_.clear();
  }
  void maxInto(std::span<std::uint8_t> master, const GridGeometry& g, const CellBounds& box) const override {
    maxGridInto(master, grid_, g, box);
  }

 private:
  struct Stamp {
    SocialEntity entity;
    Cell cell;
    CellBounds box;                 // clipped footprint
    OffsetStamp stamp;              // cost by cell offset
  };
  Stamp* find(int id) {
    for (Stamp& s : entities_)
      if (s.entity.id == id) return &s;
    return nullptr;
  }
  void rebuildTable(Stamp& s) const {
    const int r = g_.cellsFor(s.entity.inflation_radius);
    std::vector<std::uint8_t> table(static_cast<std::size_t>(2 * r * r + 1), cost::kFree);  // by squared offset
    for (std::size_t k = 0; k < table.size(); ++k)
      table[k] = costAtDistance(s.entity, std::sqrt(static_cast<double>(k)) * g_.resolution);
    s.stamp = OffsetStamp(r, table);
  }
  void place(Stamp& s) {
    s.cell = g_.cellOf(s.entity.position);
    s.box = g_.clip(CellBounds::around(s.cell, g_.cellsFor(s.entity.inflation_radius)));
    dirty_.add(s.box);
  }
  // Recomputes the dirty boxes from all entities (a moved entity's old cells must lose its
  // cost, and other entities overlapping them must keep theirs).
  void refresh() {
    for (const CellBounds& box : dirty_.boxes()) {
      const CellBounds b = g_.clip(box);
      for (int y = b.min_y; y <= b.max_y; ++y)
        std::fill_n(grid_.begin() + static_cast<std::ptrdiff_t>(g_.index({b.min_x, y})), b.max_x - b.min_x + 1, cost::kFree);
      for (const Stamp& s : entities_) s.stamp.maxInto(grid_, g_, s.cell, s.box.intersection(b));
    }
  }

  GridGeometry g_;
  std::vector<std::uint8_t> grid_;
  std::vector<Stamp> entities_;  // sorted by id
  DirtyBoxes dirty_;
};

}  // namespace lisn

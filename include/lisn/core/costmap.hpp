// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// The layered costmap of the fast loop (after Nav2's costmap_2d, with LISN's SocialLayer).
///
/// Costs follow Nav2: 0 free … 252 increasingly costly, 253 inscribed (the robot's centre
/// here means contact), 254 lethal, 255 unknown. (LISN's ROS stack used a variant where free
/// space was 100; docs/costmap.md gives the mapping.)
///
/// Layers, each on its own grid, combine into the master grid by maximum, so the result does
/// not depend on layer order and no semantic layer can lower an obstacle:
///   static     walls and objects of the scene, rasterised once, with their inflation;
///   obstacle   LiDAR returns marked lethal, cleared along each beam (a person who walked
///              away leaves no ghost), inflated like the static layer;
///   social     entities (people, objects) with cost round(C·e^{−λd}) within R, and the follow
///              entity's band costs; the fast loop moves them every tick;
///   region     semantic polygons to avoid (their cells get a cost, lethal by default) or to
///              prefer (cells outside every preferred polygon get a cost);
///   custom     any number of user SemanticLayer objects.
///
/// Updates touch only what changed: each layer reports boxes of cells that changed, and only
/// those boxes of the master grid are recomputed (Nav2's "bounds").
///
/// Invariant for determinism: every layer's cost is a pure function of its current inputs
/// (never of the order they arrived in), and layers combine by max, which is commutative.

#include "lisn/core/error.hpp"
#include "lisn/core/grid.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <sstream>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

namespace lisn {

/// Nav2's named costs.
namespace cost {
inline constexpr std::uint8_t kFree = 0;
inline constexpr std::uint8_t kMaxNonLethal = 252;  ///< the largest cost a robot may stand on
inline constexpr std::uint8_t kInscribed = 253;
inline constexpr std::uint8_t kLethal = 254;
inline constexpr std::uint8_t kUnknown = 255;
}  // namespace cost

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

// ----------------------------------------------------------------------------------------

/// The ranges every social entity is held to: by the costmap, by the tools that make entities
/// and by the schemas the model reads (lisn::ToolDispatcher::schemasJson), one source for all.
struct SocialEntityLimits {
  static constexpr double kMaxCost = 254.0;             ///< C_base and band costs ∈ [0, this]
  static constexpr double kMaxInflationRadius = 5.0;    ///< R ∈ [0, this] m
  static constexpr double kMaxDecayRate = 5.0;          ///< λ ∈ [0, this] 1/m
  static constexpr double kMaxBandDistance = 5.0;       ///< a follow band's d_max ≤ this, m
};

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

// ----------------------------------------------------------------------------------------

/// What a region mark asks of the planner.
enum class RegionMode : std::uint8_t {
  kAvoid,   ///< cells inside get `cost` (lethal by default: never enter)
  kPrefer,  ///< cells outside every preferred polygon get `cost` (stay inside if you can)
};

/// A semantic polygon marked by the slow loop ("Patient Room 3", "yellow-line zone 2").
struct RegionMark {
  int id = 0;
  std::string label;
  std::vector<Vec2> polygon;
  RegionMode mode = RegionMode::kAvoid;
  std::uint8_t cost = cost::kLethal;  ///< typical: 254 for avoid, 50–150 for prefer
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
  GridGeometry g_;
  std::vector<std::uint8_t> grid_;
  std::vector<RegionMark> marks_;  // sorted by id
  bool changed_ = false;
};

// ----------------------------------------------------------------------------------------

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
    for (const Vec2& p : points) {
      const double len = (p - origin).norm();
      if (!std::isfinite(len) || len >= hit_limit || len > obstacle_params_.obstacle_max_range) continue;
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

// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// Global planner: A* over the master costmap (8-connected, octile heuristic), and the
/// replanning rule the fast loop uses (on a schedule, and when the costmap changes along the
/// current path).
///
/// Traversal: inscribed (253), lethal (254) and — unless allowed — unknown (255) cells are
/// impassable; a step into a cell of cost c costs length·(1 + cost_weight·c/252), so the path
/// keeps away from people and marked regions when the detour is worth it. Diagonal steps may
/// not cut a corner of an impassable cell. Ties in the open list break by cell index, so the
/// result is deterministic.
///
/// An impassable goal (on an object, in an avoided region, in a wall's inflation) is
/// approached: the plan ends in the passable cell within snap_radius that minimises path
/// cost + snap_penalty × its distance to the goal.

#include "lisn/core/costmap.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace lisn {

struct PlannerParams {
  double cost_weight = 3.0;        ///< ≥ 0: how much a cell's cost lengthens a step through it
  /// m: an impassable start moves to the nearest passable cell within it; an impassable goal
  /// is approached to a passable cell within it (below)
  double snap_radius = 1.0;
  /// m of path per m of distance from an impassable goal: how much farther from the goal the
  /// approach may end to save path (10: a cell 0.1 m farther must save more than 1 m of path);
  /// at least 1.0824
  double snap_penalty = 10.0;
  bool allow_unknown = false;      ///< whether 255 cells are passable (at cost 252)
  double replan_period_s = 1.0;    ///< s: replan at least this often
  int replan_cost_change = 50;     ///< a path cell whose cost changed by ≥ this triggers a replan
};

enum class PlanStatus : std::uint8_t {
  kOk,
  kNoPath,            ///< start and goal are not connected through passable cells
  kStartOutsideMap,
  kGoalOutsideMap,
  kStartBlocked,      ///< no passable cell within snap_radius of the start
  kGoalBlocked,       ///< no passable cell within snap_radius of the goal
};

inline const char* toString(PlanStatus s) {
  switch (s) {
    case PlanStatus::kOk: return "ok";
    case PlanStatus::kNoPath: return "no_path";
    case PlanStatus::kStartOutsideMap: return "start_outside_map";
    case PlanStatus::kGoalOutsideMap: return "goal_outside_map";
    case PlanStatus::kStartBlocked: return "start_blocked";
    case PlanStatus::kGoalBlocked: return "goal_blocked";
  }
  return "unknown";
}

struct PlanResult {
  PlanStatus status = PlanStatus::kNoPath;
  std::vector<Vec2> path;          ///< map frame, start to goal; empty unless status is kOk
  std::vector<std::uint32_t> cells;  ///< the cell indices of the path
  double cost = 0.0;               ///< the A* cost of the path (m, cost-weighted)
  bool start_snapped = false;
  bool goal_snapped = false;
  std::size_t expanded = 0;        ///< cells expanded
  [[nodiscard]] bool ok() const { return status == PlanStatus::kOk; }
};

/// A* with buffers reused across calls (no allocation once they have grown to the map size).
class AStarPlanner {
 public:
  /// Throws lisn::Error for a snap_radius that is negative or not finite, a snap_penalty
  /// below 1.0824 (the approach search's stopping bound needs it) or a negative cost_weight.
  explicit AStarPlanner(PlannerParams params = {}) : params_(params) {
    if (!(params_.snap_radius >= 0.0 && std::isfinite(params_.snap_radius)) || !(params_.snap_penalty >= kMinSnapPenalty) ||
        !std::isfinite(params_.snap_penalty) || !(params_.cost_weight >= 0.0 && std::isfinite(params_.cost_weight)))
      throw Error("PlannerParams: snap_radius must be finite and >= 0, snap_penalty finite and >= 1.0824, cost_weight finite and >= 0");
  }
  static constexpr double kMinSnapPenalty = 1.0824;  ///< octile ÷ Euclidean distance, at most
  [[nodiscard]] const PlannerParams& params() const { return params_; }

  [[nodiscard]] bool passable(std::uint8_t c) const {
    return c < cost::kInscribed || (c == cost::kUnknown && params_.allow_unknown);
  }

  /// Plans from `start` to `goal` on `map` into `out` (reusing its storage).
  void plan(const LayeredCostmap& map, const Vec2& start, const Vec2& goal, PlanResult& out) {
    const GridGeometry& g = map.geometry();
    out.path.clear();
    out.cells.clear();
    out.cost = 0.0;
    out.expanded = 0;
    out.start_snapped = out.goal_snapped = false;
    const auto start_cell = g.worldToCell(start);
    const auto goal_cell = g.worldToCell(goal);
    if (!start_cell) return fail(out, PlanStatus::kStartOutsideMap);
    if (!goal_cell) return fail(out, PlanStatus::kGoalOutsideMap);
    const auto s = snap(map, *start_cell, start);
    if (!s) return fail(out, PlanStatus::kStartBlocked);
    const auto t = snap(map, *goal_cell, goal);
    if (!t) return fail(out, PlanStatus::kGoalBlocked);
    out.start_snapped = !(*s == *start_cell);
    out.goal_snapped = !(*t == *goal_cell);
    // An impassable goal is approached: the search aims at it and ends in the passable cell
    // of the snap disc that minimises path cost + snap_penalty × distance to the goal. The
    // nearest cell wins unless it is much dearer to reach: the inside of an object seen from
    // one side only is free in the costmap, but reached the long way round, and so is the
    // far side of a wall.
    const bool approach = out.goal_snapped;
    const Cell aim = approach ? *goal_cell : *t;

    resize(g.cellCount());
    nextGeneration();
    const std::size_t si = g.index(*s);
    std::size_t ti = g.index(*t);
    startOpen(heuristic(g, *s, aim), g.resolution);
    touch(si);
    g_cost_[si] = 0.0;
    parent_step_[si] = kNoStep;
    pushOpen(heuristic(g, *s, aim), static_cast<std::uint32_t>(si));
    std::optional<std::size_t> best_approach;
    double best_objective = std::numeric_limits<double>::infinity();
    const double diag = std::sqrt(2.0) * g.resolution;
    // The step costs by the cell's cost, straight and diagonal: the same expression, once.
    for (int v = 0; v < 256; ++v) {
      const double factor_term = params_.cost_weight * stepCost(static_cast<std::uint8_t>(v)) / cost::kMaxNonLethal;
      step_[0][static_cast<std::size_t>(v)] = g.resolution * (1.0 + factor_term);
      step_[1][static_cast<std::size_t>(v)] = diag * (1.0 + factor_term);
    }
    const std::uint8_t* master = map.master().data();
    const auto w = static_cast<std::ptrdiff_t>(g.width);
    bool found = false;
    for (std::uint32_t popped; popOpen(popped);) {
      const std::size_t ci = popped;
      if (stamp_[ci] == closed_stamp_) continue;
      stamp_[ci] = closed_stamp_;
      ++out.expanded;
      if (!approach && ci == ti) {
        found = true;
        break;
      }
      const Cell c = g.cellAt(ci);
      const double g_here = g_cost_[ci];
      if (approach) {
        // Keys rise monotonically. For a disc cell d reached through this one, its objective
        // g(d) + k·|d − goal| ≥ g + octile(c, d) + k·|d − goal| ≥ key − 0.77 cells, since
        // octile(c, aim) ≤ octile(c, d) + 1.0824·|d − aim| and |d − aim| ≤ |d − goal| + 0.71
        // cells, when k = snap_penalty ≥ 1.0824 (octile ÷ Euclidean at most): once the key is
        // a cell past the best objective, nothing better remains.
        if (best_approach && g_here + heuristic(g, c, aim) - g.resolution >= best_objective) break;
        const double d = (g.cellCenter(c) - goal).norm();
        if (d <= params_.snap_radius && g_here + params_.snap_penalty * d < best_objective) {
          best_objective = g_here + params_.snap_penalty * d;
          best_approach = ci;
        }
      }
      // A neighbour reached by step k: relax it (the same for interior and border cells).
      auto relax = [&](int k, std::size_t ni, Cell n) {
        const double cand = g_here + step_[k < 4 ? 0 : 1][master[ni]];
        touch(ni);
        if (cand < g_cost_[ni]) {
          g_cost_[ni] = cand;
          parent_step_[ni] = static_cast<std::uint8_t>(k);
          pushOpen(cand + heuristic(g, n, aim), static_cast<std::uint32_t>(ni));
        }
      };
      if (c.x > 0 && c.y > 0 && c.x < g.width - 1 && c.y < g.height - 1) {
        // Away from the border every neighbour is in the grid: index arithmetic, no checks,
        // and the straight neighbours' passability reused by the corner test.
        const auto at = [&](int k) { return static_cast<std::size_t>(static_cast<std::ptrdiff_t>(ci) + kDx[k] + kDy[k] * w); };
        bool open_side[4];
#pragma GCC unroll 4
        for (int k = 0; k < 4; ++k) {
          const std::size_t ni = at(k);
          open_side[k] = passable(master[ni]);
          if (open_side[k] && stamp_[ni] != closed_stamp_) relax(k, ni, {c.x + kDx[k], c.y + kDy[k]});
        }
#pragma GCC unroll 4
        for (int k = 4; k < 8; ++k) {
          // Step k is (kDx, kDy): its sides are the straight steps along x (0 or 1) and y (2 or 3).
          if (!open_side[kDx[k] > 0 ? 0 : 1] || !open_side[kDy[k] > 0 ? 2 : 3]) continue;
          const std::size_t ni = at(k);
          if (stamp_[ni] == closed_stamp_ || !passable(master[ni])) continue;
          relax(k, ni, {c.x + kDx[k], c.y + kDy[k]});
        }
        continue;
      }
      for (int k = 0; k < 8; ++k) {
        const Cell n{c.x + kDx[k], c.y + kDy[k]};
        if (!g.contains(n)) continue;
        const std::size_t ni = g.index(n);
        if (stamp_[ni] == closed_stamp_ || !passable(master[ni])) continue;
        if (k >= 4 && !(passable(map.cost({c.x + kDx[k], c.y})) && passable(map.cost({c.x, c.y + kDy[k]})))) continue;  // no corner cutting
        relax(k, ni, n);
      }
    }
    if (approach && best_approach) {
      found = true;
      ti = *best_approach;
    }
    if (!found) return fail(out, PlanStatus::kNoPath);
    const Cell reached = g.cellAt(ti);
    out.status = PlanStatus::kOk;
    out.cost = g_cost_[ti];
    for (std::size_t i = ti;; i = g.index(stepBack(g.cellAt(i), parent_step_[i]))) {
      out.cells.push_back(static_cast<std::uint32_t>(i));
      if (i == si) break;
    }
    std::reverse(out.cells.begin(), out.cells.end());
    out.path.reserve(out.cells.size() + 1);
    out.path.push_back(out.start_snapped ? g.cellCenter(*s) : start);
    for (std::size_t k = 1; k + 1 < out.cells.size(); ++k) out.path.push_back(g.cellCenter(g.cellAt(out.cells[k])));
    out.path.push_back(out.goal_snapped ? g.cellCenter(reached) : goal);
  }

  PlanResult plan(const LayeredCostmap& map, const Vec2& start, const Vec2& goal) {
    PlanResult r;
    plan(map, start, goal, r);
    return r;
  }

 private:
  static constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
  static constexpr int kDx[8] = {1, -1, 0, 0, 1, 1, -1, -1};
  static constexpr int kDy[8] = {0, 0, 1, -1, 1, -1, 1, -1};
  static constexpr std::uint8_t kNoStep = 8;
  // The cell that step k reached `c` from.
  static Cell stepBack(Cell c, std::uint8_t k) { return {c.x - kDx[k], c.y - kDy[k]}; }

  static void fail(PlanResult& out, PlanStatus s) {
    out.status = s;
    out.path.clear();
    out.cells.clear();
  }
  [[nodiscard]] static double stepCost(std::uint8_t c) {
    return static_cast<double>(c == cost::kUnknown ? cost::kMaxNonLethal : c);
  }
  [[nodiscard]] static double heuristic(const GridGeometry& g, Cell a, Cell b) {
    const double dx = std::abs(a.x - b.x), dy = std::abs(a.y - b.y);
    return (std::max(dx, dy) + (std::sqrt(2.0) - 1.0) * std::min(dx, dy)) * g.resolution;
  }
  // The passable cell nearest to `p` within snap_radius (ties: lowest index), or nothing.
  [[nodiscard]] std::optional<Cell> snap(const LayeredCostmap& map, Cell c, const Vec2& p) const {
    if (passable(map.cost(c))) return c;
    const GridGeometry& g = map.geometry();
    const int r = g.cellsFor(params_.snap_radius);
    const CellBounds box = g.clip(CellBounds::around(c, r));
    std::optional<Cell> best;
    double best_d = params_.snap_radius * params_.snap_radius + 1e-12;
    for (int y = box.min_y; y <= box.max_y; ++y)
      for (int x = box.min_x; x <= box.max_x; ++x) {
        if (!passable(map.cost({x, y}))) continue;
        const double d = (g.cellCenter({x, y}) - p).squaredNorm();
        if (d < best_d) best_d = d, best = Cell{x, y};
      }
    return best;
  }
  void resize(std::size_t n) {
    if (g_cost_.size() == n) return;
    // The open list of a plan across the map holds about a key per cell: reserved once, it
    // never grows by copying (measured: a third of an episode's page faults).
    pool_.reserve(n);
    pool_next_.reserve(n);
    // The current bucket's heap: its working size, reserved too, so that a plan larger than
    // the episode's earlier ones does not grow it mid-episode.
    heap_.reserve(std::min<std::size_t>(n, std::size_t{1} << 14));
    g_cost_.assign(n, 0.0);
    parent_step_.assign(n, kNoStep);
    stamp_.assign(n, 0);
    open_stamp_ = closed_stamp_ = 0;
  }
  void touch(std::size_t i) {
    if (stamp_[i] < open_stamp_) {
      stamp_[i] = open_stamp_;
      g_cost_[i] = std::numeric_limits<double>::infinity();
    }
  }

  PlannerParams params_;
  std::vector<double> g_cost_;
  std::vector<std::uint8_t> parent_step_;  // the step k (kDx, kDy) that reached each cell: a byte, not an index, to keep the arrays in cache
  // The plan that last saw each cell: open_stamp_ seen, closed_stamp_ expanded, older unseen.
  std::vector<std::uint32_t> stamp_;
  std::uint32_t open_stamp_ = 0, closed_stamp_ = 0;
  void nextGeneration() {
    if (closed_stamp_ >= std::numeric_limits<std::uint32_t>::max() - 2) {  // after 2^31 plans
      std::fill(stamp_.begin(), stamp_.end(), 0u);
      open_stamp_ = closed_stamp_ = 0;
    }
    open_stamp_ = closed_stamp_ + 1;
    closed_stamp_ = open_stamp_ + 1;
  }
  // The open list. Keys order by (f, index), a strict total order, so the pop order is that
  // of any exact priority queue. A key is filed in the bucket of its f (kBucketCells wide,
  // counted from the start's f) as a linked list in one pool; the current bucket's keys are a
  // binary heap. A key whose bucket is at or below the current one goes straight into the
  // heap. The bucket is a monotone function of f, so every key in a later bucket is greater
  // than every key in the heap, whatever rounding does to f: the order is exact.
  __extension__ using Key = unsigned __int128;  // f's bits above the index: one comparison
  static Key keyOf(double f, std::uint32_t index) {
    const double non_negative = f + 0.0;  // -0 → +0: non-negative doubles order as their bits
    std::uint64_t bits;
    std::memcpy(&bits, &non_negative, sizeof bits);
    return (static_cast<Key>(bits) << 32) | index;
  }
  static constexpr double kBucketCells = 0.1;           // measured: 1 cm buckets on 0.1 m cells
  static constexpr std::uint32_t kMaxBuckets = 1u << 16;  // the last one takes every larger f
  std::vector<Key> heap_;                               // the current bucket
  std::vector<Key> pool_;                               // keys filed in later buckets
  std::vector<std::uint32_t> pool_next_, bucket_head_;  // each bucket's list in the pool
  std::uint32_t cursor_ = 0, buckets_used_ = 0;         // the heap's bucket; later ones in use: < buckets_used_
  double f0_ = 0.0, bucket_scale_ = 1.0;
  std::array<std::array<double, 256>, 2> step_{};  // step length × cost factor, straight and diagonal, by cell cost

  void startOpen(double f0, double resolution) {
    heap_.clear();
    pool_.clear();
    pool_next_.clear();
    std::fill(bucket_head_.begin(), bucket_head_.begin() + buckets_used_, kNone);
    cursor_ = buckets_used_ = 0;
    f0_ = f0;
    bucket_scale_ = 1.0 / (kBucketCells * resolution);
  }
  [[nodiscard]] std::uint32_t bucketOf(double f) const {
    const double b = (f - f0_) * bucket_scale_;
    if (!(b > 0.0)) return 0;
    if (b >= kMaxBuckets - 1) return kMaxBuckets - 1;
    return static_cast<std::uint32_t>(b);
  }
  void pushOpen(double f, std::uint32_t index) {
    const Key k = keyOf(f, index);
    const std::uint32_t b = bucketOf(f);
    if (b <= cursor_) {
      heap_.push_back(k);
      std::push_heap(heap_.begin(), heap_.end(), std::greater<>{});
      return;
    }
    if (b >= bucket_head_.size()) bucket_head_.resize(std::max<std::size_t>(b + 1, 2 * bucket_head_.size()), kNone);
    pool_.push_back(k);
    pool_next_.push_back(bucket_head_[b]);
    bucket_head_[b] = static_cast<std::uint32_t>(pool_.size() - 1);
    buckets_used_ = std::max(buckets_used_, b + 1);
  }
  bool popOpen(std::uint32_t& index) {
    while (heap_.empty()) {
      if (++cursor_ >= buckets_used_) return false;
      // A filed key whose cell has been expanded since is stale (a better key for the cell
      // came first): dropped here, not pushed and popped to be skipped. A third of the keys.
      for (std::uint32_t i = bucket_head_[cursor_]; i != kNone; i = pool_next_[i])
        if (stamp_[static_cast<std::uint32_t>(pool_[i])] != closed_stamp_) heap_.push_back(pool_[i]);
      std::make_heap(heap_.begin(), heap_.end(), std::greater<>{});
    }
    std::pop_heap(heap_.begin(), heap_.end(), std::greater<>{});
    index = static_cast<std::uint32_t>(heap_.back());
    heap_.pop_back();
    return true;
  }
};

/// Keeps the current path and says when to replan: when none exists, when the goal moved
/// by more than `goal_tolerance`, every replan_period_s, and as soon as a cell on the path
/// became impassable or its cost changed by at least replan_cost_change.
class GlobalPlanner {
 public:
  explicit GlobalPlanner(PlannerParams params = {}, double goal_tolerance = 0.1)
      : astar_(params), goal_tolerance_(goal_tolerance) {}

  [[nodiscard]] bool needsReplan(const LayeredCostmap& map, double now_s, const Vec2& goal) const {
    if (!has_plan_ || (goal - goal_).norm() > goal_tolerance_) return true;
    if (now_s - planned_at_s_ >= astar_.params().replan_period_s) return true;
    const auto master = map.master();
    for (std::size_t k = 0; k < result_.cells.size(); ++k) {
      const std::uint8_t now = master[result_.cells[k]];
      if (!astar_.passable(now) && k > 0) return true;  // the start cell may be in a social field
      if (std::abs(int{now} - int{costs_[k]}) >= astar_.params().replan_cost_change) return true;
    }
    return false;
  }
  /// Replans when needed; returns whether it did.
  bool update(const LayeredCostmap& map, double now_s, const Vec2& start, const Vec2& goal) {
    if (!needsReplan(map, now_s, goal)) return false;
    astar_.plan(map, start, goal, result_);
    has_plan_ = true;
    planned_at_s_ = now_s;
    goal_ = goal;
    costs_.clear();
    for (const std::uint32_t c : result_.cells) costs_.push_back(map.master()[c]);
    ++plans_;
    return true;
  }
  [[nodiscard]] const PlanResult& result() const { return result_; }
  [[nodiscard]] std::size_t plans() const { return plans_; }
  void reset() { has_plan_ = false; }

 private:
  AStarPlanner astar_;
  double goal_tolerance_;
  PlanResult result_;
  std::vector<std::uint8_t> costs_;
  bool has_plan_ = false;
  double planned_at_s_ = 0.0;
  Vec2 goal_ = Vec2::Zero();
  std::size_t plans_ = 0;
};

}  // namespace lisn

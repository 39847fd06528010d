// SPDX-License-Identifier: Apache-2.0
// A* over the layered costmap: shortest paths, detours, gaps, snapping, failures, replanning.
#include "lisn/core/planner.hpp"

#include "lisn/core/random.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <queue>
#include <vector>

using Catch::Matchers::WithinAbs;
using lisn::GridGeometry;
using lisn::LayeredCostmap;
using lisn::PlanStatus;
using lisn::Vec2;

namespace {
GridGeometry fine() { return {0.05, Vec2(0, 0), 200, 200}; }  // 10 m × 10 m at 5 cm

double pathLength(const std::vector<Vec2>& path) {
  double len = 0.0;
  for (std::size_t i = 1; i < path.size(); ++i) len += (path[i] - path[i - 1]).norm();
  return len;
}

// A wall along row 100 (y ∈ [5.0, 5.05)) with free cells strictly between columns `left_end`
// and `right_start`.
lisn::StaticGeometry wallWithGap(int left_end, int right_start) {
  lisn::StaticGeometry s;
  const double y = 5.025, res = 0.05;
  s.segments.push_back({Vec2(0.025, y), Vec2(left_end * res + 0.025, y)});
  s.segments.push_back({Vec2(right_start * res + 0.025, y), Vec2(9.975, y)});
  return s;
}
}  // namespace

TEST_CASE("straight line on an empty map: the octile length", "[core][planner]") {
  LayeredCostmap map(fine(), {});
  lisn::AStarPlanner planner;
  const auto r = planner.plan(map, Vec2(1.025, 1.025), Vec2(8.025, 1.025));
  REQUIRE(r.ok());
  CHECK_THAT(r.cost, WithinAbs(7.0, 1e-9));  // 140 straight steps of 5 cm, cost 0
  CHECK_THAT(pathLength(r.path), WithinAbs(7.0, 1e-9));
  CHECK(r.path.front() == Vec2(1.025, 1.025));
  CHECK(r.path.back() == Vec2(8.025, 1.025));
  // A diagonal: 100 diagonal steps → 100·√2·0.05.
  const auto d = planner.plan(map, Vec2(1.025, 1.025), Vec2(6.025, 6.025));
  REQUIRE(d.ok());
  CHECK_THAT(d.cost, WithinAbs(100 * std::sqrt(2.0) * 0.05, 1e-9));
}

TEST_CASE("detours around a forbidden region", "[core][planner]") {
  LayeredCostmap map(fine(), {});
  const std::vector<Vec2> zone{Vec2(4, 0), Vec2(6, 0), Vec2(6, 7), Vec2(4, 7)};
  map.regions().setMark({.id = 1, .label = "yellow-line zone", .polygon = zone});
  map.update();
  lisn::AStarPlanner planner;
  const auto r = planner.plan(map, Vec2(1, 3), Vec2(9, 3));
  REQUIRE(r.ok());
  for (const Vec2& p : r.path) CHECK_FALSE(lisn::containsPoint(zone, p));
  const double top = std::max_element(r.path.begin(), r.path.end(), [](auto& a, auto& b) { return a.y() < b.y(); })->y();
  CHECK(top >= 7.0);  // it went around the top of the zone
  // Shortest way round: octile (3, 4) up to the zone's corner, 2 m along its top, octile (3, 4)
  // down: 2·(4 + (√2 − 1)·3) + 2 = 12.485 m (the straight line is 8 m).
  CHECK(pathLength(r.path) >= 2 * (4 + (std::sqrt(2.0) - 1) * 3) + 2 - 1e-9);
  CHECK(pathLength(r.path) < 12.8);
}

TEST_CASE("passes a gap just wider than the robot and refuses one just narrower", "[core][planner]") {
  // Inscribed radius 0.33 m: a cell is passable when its centre is > 0.33 m from every wall
  // cell centre. 13 free cells (0.70 m between wall cell centres): the middle one is 7 cells =
  // 0.35 m from both sides → passable. 11 free cells (0.60 m): 6 cells = 0.30 m → inscribed.
  lisn::AStarPlanner planner;
  const Vec2 start(5.0, 2.0), goal(5.0, 8.0);
  SECTION("0.70 m") {
    LayeredCostmap map(fine(), wallWithGap(90, 104));
    const auto r = planner.plan(map, start, goal);
    REQUIRE(r.ok());
    bool through_gap = false;
    for (const Vec2& p : r.path)
      if (p.y() >= 5.0 && p.y() < 5.05) through_gap = std::abs(p.x() - 4.875) < 1e-9;  // column 97
    CHECK(through_gap);
  }
  SECTION("0.60 m") {
    LayeredCostmap map(fine(), wallWithGap(90, 102));
    const auto r = planner.plan(map, start, goal);
    CHECK(r.status == PlanStatus::kNoPath);
    CHECK(r.path.empty());
  }
}

TEST_CASE("costs push the path away from a person when the detour is cheap", "[core][planner]") {
  LayeredCostmap map(fine(), {});
  lisn::AStarPlanner planner;
  const Vec2 start(1, 5), goal(9, 5), person(5, 5.2);
  map.social().setEntity({.id = 1, .position = person, .cost_value = 200, .inflation_radius = 1.5, .decay_rate = 1.0});
  map.update();
  const auto r = planner.plan(map, start, goal);
  REQUIRE(r.ok());
  double closest = 1e9;
  for (const Vec2& p : r.path) closest = std::min(closest, (p - person).norm());
  CHECK(closest > 0.8);  // the straight line would pass at 0.2 m
  lisn::AStarPlanner blind({.cost_weight = 0.0});
  const auto b = blind.plan(map, start, goal);
  double blind_closest = 1e9;
  for (const Vec2& p : b.path) blind_closest = std::min(blind_closest, (p - person).norm());
  CHECK(blind_closest < 0.25);  // without cost weighting, the straight line
}

TEST_CASE("start or goal in an obstacle: snapped within the bound, else a reason", "[core][planner]") {
  lisn::StaticGeometry scene;
  scene.polygons.push_back({Vec2(4, 4), Vec2(6, 4), Vec2(6, 6), Vec2(4, 6)});
  LayeredCostmap map(fine(), scene);
  lisn::AStarPlanner planner;  // snap_radius 1 m
  // Start 0.1 m inside the block. Its first lethal column is 80 (centre 4.025); a cell is
  // passable when its centre is > 0.33 m from that, so the nearest is column 73 (centre 3.675,
  // 0.35 m away), on the start's row.
  auto r = planner.plan(map, Vec2(4.1, 5.01), Vec2(1, 1));
  REQUIRE(r.ok());
  CHECK(r.start_snapped);
  CHECK(map.costAt(r.path.front()) < lisn::cost::kInscribed);
  CHECK_THAT(r.path.front().x(), WithinAbs(3.675, 1e-9));
  CHECK_THAT(r.path.front().y(), WithinAbs(5.025, 1e-9));
  // The goal in the block's middle is 1 m + 0.33 m from free space: blocked.
  r = planner.plan(map, Vec2(1, 1), Vec2(5, 5));
  CHECK(r.status == PlanStatus::kGoalBlocked);
  r = planner.plan(map, Vec2(-1, 1), Vec2(1, 1));
  CHECK(r.status == PlanStatus::kStartOutsideMap);
  r = planner.plan(map, Vec2(1, 1), Vec2(1, 10));
  CHECK(r.status == PlanStatus::kGoalOutsideMap);
  CHECK(std::string(lisn::toString(PlanStatus::kGoalBlocked)) == "goal_blocked");
}

TEST_CASE("an impassable goal is approached: the cheapest of path + 10 × distance, not the nearest cell", "[core][planner]") {
  // A wall down x = 5 from y = 0 to y = 9 (the way round is by the top, y > 9). The goal is
  // 0.1 m east of it: the nearest passable cell is on the east side, 0.35 m from the wall
  // face, but reached from the west only by a 9 m detour; the west side's cell is 0.25 m
  // farther from the goal. Approached, the plan ends on the west side.
  lisn::StaticGeometry scene;
  scene.segments.push_back({Vec2(5.0, 0.0), Vec2(5.0, 9.0)});
  LayeredCostmap map(fine(), scene);
  lisn::AStarPlanner planner;  // snap_radius 1 m, snap_penalty 10
  const Vec2 start(2.0, 5.0), goal(5.1, 5.0);
  const auto r = planner.plan(map, start, goal);
  REQUIRE(r.ok());
  CHECK(r.goal_snapped);
  CHECK(r.path.back().x() < 5.0);               // the robot's side
  CHECK((r.path.back() - goal).norm() <= 1.0);  // within the snap radius
  CHECK(pathLength(r.path) < 4.0);              // no detour round the top
  // By an independent route: plan to every passable cell of the disc and take the least
  // cost + 10 × distance. The approach's objective must equal it.
  double best = std::numeric_limits<double>::infinity();
  const GridGeometry g = map.geometry();
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) {
      const Vec2 c = g.cellCenter({x, y});
      const double d = (c - goal).norm();
      if (d > 1.0 || map.cost({x, y}) >= lisn::cost::kInscribed) continue;
      const auto to = planner.plan(map, start, c);
      if (to.ok()) best = std::min(best, to.cost + 10.0 * d);
    }
  CHECK_THAT(r.cost + 10.0 * (r.path.back() - goal).norm(), WithinAbs(best, 1e-9));
  // The nearest passable cell, east, is what a plain snap would have taken.
  const auto east = planner.plan(map, Vec2(8.0, 5.0), goal);
  REQUIRE(east.ok());
  CHECK(east.path.back().x() > 5.0);  // from the east, the east side
}

TEST_CASE("an enclosed goal gives no_path, not a crash", "[core][planner]") {
  lisn::StaticGeometry scene;
  for (const auto& [a, b] : {std::pair{Vec2(6, 6), Vec2(9, 6)}, {Vec2(9, 6), Vec2(9, 9)}, {Vec2(9, 9), Vec2(6, 9)},
                             std::pair{Vec2(6, 9), Vec2(6, 6)}})
    scene.segments.push_back({a, b});
  LayeredCostmap map(fine(), scene);
  lisn::AStarPlanner planner;
  const auto r = planner.plan(map, Vec2(1, 1), Vec2(7.5, 7.5));
  CHECK(r.status == PlanStatus::kNoPath);
  CHECK(r.expanded > 1000);  // it searched the reachable space
}

TEST_CASE("plans are deterministic and reuse their buffers", "[core][planner]") {
  LayeredCostmap map(fine(), wallWithGap(60, 140));
  lisn::AStarPlanner planner;
  lisn::PlanResult a, b;
  planner.plan(map, Vec2(1, 1), Vec2(9, 9), a);
  planner.plan(map, Vec2(2, 2), Vec2(8, 1), b);
  planner.plan(map, Vec2(1, 1), Vec2(9, 9), b);
  REQUIRE(a.ok());
  CHECK(a.path == b.path);
  CHECK(a.cells == b.cells);
}

TEST_CASE("replanning: on a schedule, when the path's cells change, when the goal moves", "[core][planner]") {
  LayeredCostmap map(fine(), {});
  lisn::GlobalPlanner planner({.replan_period_s = 2.0, .replan_cost_change = 50});
  const Vec2 start(1, 5), goal(9, 5);
  CHECK(planner.update(map, 0.0, start, goal));  // first plan
  CHECK_FALSE(planner.update(map, 0.5, start, goal));
  CHECK(planner.update(map, 2.0, start, goal));  // schedule
  // A person steps onto the path: cost changes along it → replan now.
  // (At a cell centre, so that the lethal disc is exactly the cells within 0.5 m of it.)
  const Vec2 person(5.025, 5.025);
  map.social().setEntity({.id = 1, .position = person, .cost_value = 254, .inflation_radius = 0.5, .decay_rate = 0.0});
  map.update();
  CHECK(planner.needsReplan(map, 2.1, goal));
  CHECK(planner.update(map, 2.1, start, goal));
  REQUIRE(planner.result().ok());
  for (const Vec2& p : planner.result().path) CHECK((p - person).norm() > 0.5);
  // A change away from the path does not trigger a replan.
  map.social().setEntity({.id = 2, .position = Vec2(2, 9), .cost_value = 254, .inflation_radius = 0.5, .decay_rate = 0.0});
  map.update();
  CHECK_FALSE(planner.needsReplan(map, 2.2, goal));
  CHECK(planner.needsReplan(map, 2.2, Vec2(9, 6)));  // the goal moved by 1 m
  CHECK(planner.plans() == 3);
}

namespace {
// A user layer of arbitrary costs, to put the planner on fields no scene makes.
class FieldLayer final : public lisn::SemanticLayer {
 public:
  explicit FieldLayer(std::vector<std::uint8_t> costs) : costs_(std::move(costs)) {}
  void takeDirty(lisn::DirtyBoxes&) override {}
  void maxInto(std::span<std::uint8_t> master, const GridGeometry& g, const lisn::CellBounds& box) const override {
    const lisn::CellBounds b = g.clip(box);
    for (int y = b.min_y; y <= b.max_y; ++y)
      for (int x = b.min_x; x <= b.max_x; ++x) master[g.index({x, y})] = std::max(master[g.index({x, y})], costs_[g.index({x, y})]);
  }

 private:
  std::vector<std::uint8_t> costs_;
};

struct ReferencePlan {
  std::vector<std::uint32_t> cells;
  double cost = 0.0;
  std::size_t expanded = 0;
};

// The planner's rules written the plain way: std::priority_queue on (f, index), per-cell
// arrays, no tables. The same arithmetic in the same order, so equal results are bit-equal.
ReferencePlan referenceAStar(const LayeredCostmap& map, lisn::Cell s, lisn::Cell t, double cost_weight) {
  const GridGeometry& g = map.geometry();
  const auto passable = [&](int x, int y) { return g.contains({x, y}) && map.cost({x, y}) < lisn::cost::kInscribed; };
  const auto h = [&](int x, int y) {
    const double dx = std::abs(x - t.x), dy = std::abs(y - t.y);
    return (std::max(dx, dy) + (std::sqrt(2.0) - 1.0) * std::min(dx, dy)) * g.resolution;
  };
  using Entry = std::pair<double, std::size_t>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<>> open;
  std::vector<double> best(g.cellCount(), std::numeric_limits<double>::infinity());
  std::vector<std::size_t> parent(g.cellCount(), 0);
  std::vector<bool> closed(g.cellCount(), false);
  const std::size_t si = g.index(s), ti = g.index(t);
  best[si] = 0.0;
  open.push({h(s.x, s.y), si});
  ReferencePlan out;
  const int dx[8] = {1, -1, 0, 0, 1, 1, -1, -1}, dy[8] = {0, 0, 1, -1, 1, -1, 1, -1};
  while (!open.empty()) {
    const std::size_t ci = open.top().second;
    open.pop();
    if (closed[ci]) continue;
    closed[ci] = true;
    ++out.expanded;
    if (ci == ti) break;
    const lisn::Cell c = g.cellAt(ci);
    for (int k = 0; k < 8; ++k) {
      const int nx = c.x + dx[k], ny = c.y + dy[k];
      if (!passable(nx, ny) || closed[g.index({nx, ny})]) continue;
      if (k >= 4 && !(passable(c.x + dx[k], c.y) && passable(c.x, c.y + dy[k]))) continue;
      const std::size_t ni = g.index({nx, ny});
      const double length = k < 4 ? g.resolution : std::sqrt(2.0) * g.resolution;
      const double cand = best[ci] + length * (1.0 + cost_weight * map.cost({nx, ny}) / lisn::cost::kMaxNonLethal);
      if (cand < best[ni]) {
        best[ni] = cand;
        parent[ni] = ci;
        open.push({cand + h(nx, ny), ni});
      }
    }
  }
  if (!closed[ti]) return out;
  out.cost = best[ti];
  for (std::size_t i = ti;; i = parent[i]) {
    out.cells.push_back(static_cast<std::uint32_t>(i));
    if (i == si) break;
  }
  std::reverse(out.cells.begin(), out.cells.end());
  return out;
}
}  // namespace

TEST_CASE("A* expands and returns exactly what a plain priority-queue A* does", "[core][planner]") {
  // Random fields with plateaus (many equal f, so the tie order matters), steep costs and
  // walls; the bucketed open list and the step tables must not change a single decision.
  lisn::Rng rng(2024);
  const GridGeometry g{0.1, Vec2(-3, -2), 90, 70};
  int compared = 0, plateaus = 0;
  for (int trial = 0; trial < 24; ++trial) {
    std::vector<std::uint8_t> field(g.cellCount(), 0);
    const int blobs = static_cast<int>(rng.below(40));
    for (int b = 0; b < blobs; ++b) {
      const int cx = static_cast<int>(rng.below(90)), cy = static_cast<int>(rng.below(70)), r = 1 + static_cast<int>(rng.below(8));
      // Levels: free plateaus, mid costs, and impassable (253/254) blobs.
      const std::uint8_t level = std::array<std::uint8_t, 6>{0, 40, 120, 252, 253, 254}[rng.below(6)];
      for (int y = std::max(0, cy - r); y <= std::min(69, cy + r); ++y)
        for (int x = std::max(0, cx - r); x <= std::min(89, cx + r); ++x) field[g.index({x, y})] = level;
    }
    if (trial % 3 == 0)  // a noisy field: almost no ties
      for (auto& c : field)
        if (c < 253) c = static_cast<std::uint8_t>(std::min<std::uint64_t>(252, c + rng.below(30)));
    LayeredCostmap map(g, {});
    map.addLayer(std::make_unique<FieldLayer>(field));
    map.update();
    lisn::AStarPlanner planner;
    for (int q = 0; q < 6; ++q) {
      const lisn::Cell s{static_cast<int>(rng.below(90)), static_cast<int>(rng.below(70))};
      const lisn::Cell t{static_cast<int>(rng.below(90)), static_cast<int>(rng.below(70))};
      if (map.cost(s) >= lisn::cost::kInscribed || map.cost(t) >= lisn::cost::kInscribed) continue;
      const auto ours = planner.plan(map, g.cellCenter(s), g.cellCenter(t));
      const auto ref = referenceAStar(map, s, t, planner.params().cost_weight);
      INFO("trial " << trial << " query " << q);
      CHECK(ours.expanded == ref.expanded);
      CHECK(ours.cells == ref.cells);
      CHECK(ours.ok() == !ref.cells.empty());
      if (ours.ok()) CHECK(ours.cost == ref.cost);  // bit for bit
      ++compared;
      plateaus += trial % 3 != 0;
    }
  }
  CHECK(compared > 100);
  CHECK(plateaus > 60);
}

// SPDX-License-Identifier: Apache-2.0
// Grid conversions, rasterisation, each costmap layer, their max-combination, LiDAR clearing
// and the incremental update.
#include "lisn/core/costmap.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

using lisn::Cell;
using lisn::CellBounds;
using lisn::GridGeometry;
using lisn::LayeredCostmap;
using lisn::Vec2;
namespace cost = lisn::cost;

namespace {
// 10 m × 10 m at 0.1 m, origin (0, 0): cell (i, j) covers [0.1i, 0.1i + 0.1) × [0.1j, 0.1j + 0.1).
GridGeometry tenByTen() { return {0.1, Vec2(0, 0), 100, 100}; }
}  // namespace

TEST_CASE("world to cell: borders, outside, centres", "[core][costmap]") {
  const GridGeometry g{0.5, Vec2(-1.0, 2.0), 4, 3};  // x ∈ [−1, 1), y ∈ [2, 3.5)
  CHECK(g.worldToCell(Vec2(-1.0, 2.0)) == Cell{0, 0});     // lower-left corner belongs to (0, 0)
  CHECK(g.worldToCell(Vec2(-0.5, 2.0)) == Cell{1, 0});     // a border belongs to the cell above/right
  CHECK(g.worldToCell(Vec2(-0.5000001, 2.4999)) == Cell{0, 0});
  CHECK(g.worldToCell(Vec2(0.999, 3.499)) == Cell{3, 2});
  CHECK_FALSE(g.worldToCell(Vec2(1.0, 2.5)).has_value());  // the right border is outside
  CHECK_FALSE(g.worldToCell(Vec2(0.0, 3.5)).has_value());  // the top border is outside
  CHECK_FALSE(g.worldToCell(Vec2(-1.0001, 2.5)).has_value());
  CHECK_FALSE(g.worldToCell(Vec2(std::nan(""), 2.5)).has_value());
  CHECK_FALSE(g.worldToCell(Vec2(1e300, 2.5)).has_value());
  CHECK(g.cellCenter({1, 2}).isApprox(Vec2(-0.25, 3.25)));
  CHECK(g.index({3, 2}) == 11);
  CHECK(g.cellAt(11) == Cell{3, 2});
  const auto cover = GridGeometry::covering(Vec2(0, 0), Vec2(1.0, 0.3), 0.1);
  CHECK(cover.width == 10);
  CHECK(cover.height == 3);
}

TEST_CASE("segment traversal visits the crossed cells in order", "[core][costmap]") {
  const GridGeometry g = tenByTen();
  std::vector<Cell> cells;
  lisn::forEachCellOnSegment(g, Vec2(0.05, 0.05), Vec2(0.35, 0.05), [&](Cell c) { cells.push_back(c); });
  CHECK(cells == std::vector<Cell>{{0, 0}, {1, 0}, {2, 0}, {3, 0}});
  cells.clear();
  // A diagonal from (0.05, 0.05) to (0.25, 0.15) crosses x = 0.1 at y = 0.075, x = 0.2 and
  // y = 0.1 together at (0.15, 0.1): 4-connected cells (0,0) (1,0) (1,1) (2,1).
  lisn::forEachCellOnSegment(g, Vec2(0.05, 0.05), Vec2(0.25, 0.15), [&](Cell c) { cells.push_back(c); });
  CHECK(cells.front() == Cell{0, 0});
  CHECK(cells.back() == Cell{2, 1});
  for (std::size_t i = 1; i < cells.size(); ++i)
    CHECK(std::abs(cells[i].x - cells[i - 1].x) + std::abs(cells[i].y - cells[i - 1].y) == 1);
  cells.clear();
  lisn::forEachCellOnSegment(g, Vec2(0.55, 0.55), Vec2(0.55, 0.55), [&](Cell c) { cells.push_back(c); });
  CHECK(cells == std::vector<Cell>{{5, 5}});
}

TEST_CASE("distance transform matches brute force", "[core][costmap]") {
  std::mt19937 rng(7);  // mt19937 is specified exactly by the standard
  const int w = 23, h = 17;
  std::vector<char> src(w * h, 0);
  for (auto& s : src) s = (rng() % 29 == 0) ? 1 : 0;
  const auto d2 = lisn::squaredDistanceTransform(w, h, [&](std::size_t i) { return src[i] != 0; }, 1000);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      int best = 1000;
      for (int yy = 0; yy < h; ++yy)
        for (int xx = 0; xx < w; ++xx)
          if (src[yy * w + xx]) best = std::min(best, (x - xx) * (x - xx) + (y - yy) * (y - yy));
      INFO(x << "," << y);
      REQUIRE(d2[y * w + x] == best);
    }
}

TEST_CASE("static layer: walls lethal, inflation by Nav2's formula", "[core][costmap]") {
  lisn::StaticGeometry scene;
  scene.segments.push_back({Vec2(5.05, 0.0), Vec2(5.05, 9.99)});  // a wall along column 50
  LayeredCostmap map(tenByTen(), scene, {.inscribed_radius = 0.33, .inflation_radius = 1.0, .cost_scaling_factor = 3.0});
  CHECK(map.cost({50, 40}) == cost::kLethal);
  CHECK(map.cost({53, 40}) == cost::kInscribed);  // d = 0.3 ≤ 0.33
  // d = 0.4: floor(252·e^{−3·0.07}) = floor(204.27…) = 204; d = 1.0: floor(252·e^{−2.01}) = 33.
  CHECK(map.cost({54, 40}) == 204);
  CHECK(map.cost({40, 40}) == 33);
  CHECK(map.cost({60, 40}) == 33);
  CHECK(map.cost({61, 40}) == cost::kFree);  // d = 1.1 > 1.0
  CHECK(map.inflationCost(0.4) == 204);
  CHECK(map.cost({-1, 0}) == cost::kLethal);  // outside the map
}

TEST_CASE("social layer: C(d) = round(C_base e^{-lambda d}) within R", "[core][costmap]") {
  LayeredCostmap map(tenByTen(), {});
  lisn::SocialEntity person{.id = 3, .position = Vec2(5.05, 5.05), .cost_value = 254, .inflation_radius = 1.0,
                            .decay_rate = 2.7685};
  map.social().setEntity(person);
  map.update();
  CHECK(map.cost({50, 50}) == 254);  // d = 0
  // d = 0.5: round(254·e^{−1.38425}) = round(63.66…) = 64; d = 1.0: round(254·e^{−2.7685}) = 16.
  CHECK(map.cost({55, 50}) == 64);
  CHECK(map.cost({50, 40}) == 16);
  CHECK(map.cost({50, 39}) == 0);  // d = 1.1 > R
  // d = √(0.3² + 0.4²) = 0.5 as well.
  CHECK(map.cost({53, 54}) == 64);
  CHECK(lisn::SocialLayer::costAtDistance(person, 0.5) == 64);

  SECTION("moving the entity moves its field and leaves nothing behind") {
    map.social().moveEntity(3, Vec2(2.05, 2.05));
    map.update();
    CHECK(map.cost({50, 50}) == 0);
    CHECK(map.cost({55, 50}) == 0);
    CHECK(map.cost({20, 20}) == 254);
    CHECK(map.cost({25, 20}) == 64);
  }
  SECTION("two overlapping entities: the max, and removing one keeps the other") {
    map.social().setEntity({.id = 4, .position = Vec2(5.55, 5.05), .cost_value = 100, .inflation_radius = 1.0, .decay_rate = 0.0});
    map.update();
    CHECK(map.cost({55, 50}) == 100);  // max(64, 100)
    CHECK(map.cost({50, 50}) == 254);
    map.social().removeEntity(4);
    map.update();
    CHECK(map.cost({55, 50}) == 64);
  }
  SECTION("out-of-range attributes are rejected, naming the field") {
    auto bad = person;
    bad.cost_value = 300;
    CHECK_THROWS_WITH(map.social().setEntity(bad), Catch::Matchers::Contains("cost_value") && Catch::Matchers::Contains("[0, 254]"));
    bad = person;
    bad.inflation_radius = 6;
    CHECK_THROWS_WITH(map.social().setEntity(bad), Catch::Matchers::Contains("inflation_radius"));
    bad = person;
    bad.decay_rate = std::nan("");
    CHECK_THROWS_WITH(map.social().setEntity(bad), Catch::Matchers::Contains("decay_rate"));
    CHECK(map.social().entity(3)->cost_value == 254);  // unchanged
  }
}

TEST_CASE("follow entity band: high inside d_min, moderate in the band, low beyond", "[core][costmap]") {
  LayeredCostmap map(tenByTen(), {});
  lisn::SocialEntity doctor{.id = 1, .position = Vec2(5.05, 5.05), .inflation_radius = 3.0};
  doctor.band = lisn::SocialEntity::Band{.d_min = 1.0, .d_max = 2.0, .inner_cost = 200, .band_cost = 40, .outer_cost = 10};
  map.social().setEntity(doctor);
  map.update();
  CHECK(map.cost({55, 50}) == 200);  // d = 0.5
  CHECK(map.cost({65, 50}) == 40);   // d = 1.5
  CHECK(map.cost({70, 50}) == 40);   // d = 2.0: the band is closed
  CHECK(map.cost({75, 50}) == 10);   // d = 2.5
  CHECK(map.cost({81, 50}) == 0);    // d = 3.1 > R
}

TEST_CASE("layers combine by max: a social entity next to a wall keeps 254 on the wall", "[core][costmap]") {
  lisn::StaticGeometry scene;
  scene.segments.push_back({Vec2(5.05, 0.0), Vec2(5.05, 9.99)});
  LayeredCostmap map(tenByTen(), scene);
  map.social().setEntity({.id = 1, .position = Vec2(5.55, 5.05), .cost_value = 120, .inflation_radius = 2.0, .decay_rate = 0.0});
  map.regions().setMark({.id = 1, .label = "zone", .polygon = {Vec2(4, 4), Vec2(6, 4), Vec2(6, 6), Vec2(4, 6)},
                         .mode = lisn::RegionMode::kAvoid, .cost = 90});
  map.update();
  CHECK(map.cost({50, 50}) == cost::kLethal);     // wall, under both
  CHECK(map.cost({52, 50}) == cost::kInscribed);  // inflation 253 beats social 120
  CHECK(map.cost({56, 50}) == 120);               // social beats region 90 and inflation
  CHECK(map.cost({45, 45}) == std::max<int>({90, 120, map.inflationCost(0.5)}));
  CHECK(map.cost({45, 70}) == map.inflationCost(0.5));  // outside the zone and beyond R: inflation alone
}

TEST_CASE("region layer: avoid marks inside, prefer marks outside", "[core][costmap]") {
  LayeredCostmap map(tenByTen(), {});
  map.regions().setMark({.id = 7, .label = "Patient Room 1", .polygon = {Vec2(1, 1), Vec2(3, 1), Vec2(3, 3), Vec2(1, 3)}});
  map.update();
  CHECK(map.cost({20, 20}) == cost::kLethal);
  CHECK(map.cost({10, 10}) == cost::kLethal);  // centre (1.05, 1.05) inside
  CHECK(map.cost({9, 10}) == 0);
  CHECK(map.cost({30, 20}) == 0);  // centre (3.05, …) outside
  map.regions().setMark({.id = 8, .label = "hallway", .polygon = {Vec2(0, 5), Vec2(10, 5), Vec2(10, 6), Vec2(0, 6)},
                         .mode = lisn::RegionMode::kPrefer, .cost = 60});
  map.update();
  CHECK(map.cost({50, 55}) == 0);   // inside the preferred hallway
  CHECK(map.cost({50, 80}) == 60);  // outside it
  CHECK(map.cost({20, 20}) == cost::kLethal);
  map.regions().removeMark(7);
  map.regions().removeMark(8);
  map.update();
  CHECK(map.cost({20, 20}) == 0);
  CHECK(map.cost({50, 80}) == 0);
  CHECK_THROWS_WITH(map.regions().setMark({.id = 9, .label = "flat", .polygon = {Vec2(0, 0), Vec2(1, 1), Vec2(2, 2)}}),
                    Catch::Matchers::Contains("region 'flat'") && Catch::Matchers::Contains("zero area"));
}

TEST_CASE("obstacle layer: marks returns, clears along beams, no ghosts", "[core][costmap]") {
  LayeredCostmap map(tenByTen(), {}, {.inscribed_radius = 0.33, .inflation_radius = 0.5, .cost_scaling_factor = 3.0});
  const Vec2 sensor(1.05, 5.05);
  std::vector<Vec2> scan{Vec2(4.05, 5.05), Vec2(1.05, 8.05)};  // a person ahead, a wall-less beam up
  map.updateScan(sensor, scan, 30.0);
  map.update();
  CHECK(map.cost({40, 50}) == cost::kLethal);
  CHECK(map.cost({43, 50}) == cost::kInscribed);  // inflated: d = 0.3
  CHECK(map.cost({10, 80}) == cost::kLethal);

  // The person walks away to (6.05, 5.05): the beam now passes through the old cell.
  scan[0] = Vec2(6.05, 5.05);
  map.updateScan(sensor, scan, 30.0);
  map.update();
  CHECK(map.cost({40, 50}) == cost::kFree);  // cleared, and its inflation too
  CHECK(map.cost({43, 50}) == cost::kFree);
  CHECK(map.cost({60, 50}) == cost::kLethal);

  SECTION("a beam that hits nothing clears without marking") {
    const std::vector<Vec2> miss{Vec2(1.05 + 30.0, 5.05)};
    map.updateScan(sensor, miss, 30.0);
    map.update();
    CHECK(map.cost({60, 50}) == cost::kFree);  // the raytrace range (6 m) reaches x = 7.05
  }
  SECTION("returns beyond obstacle_max_range are not marked") {
    lisn::LayeredCostmap short_range(tenByTen(), {}, {}, {.obstacle_max_range = 2.0, .raytrace_max_range = 3.0});
    short_range.updateScan(sensor, scan, 30.0);  // both returns are 3 and 5 m away
    short_range.update();
    CHECK(short_range.cost({10, 80}) == cost::kFree);
    CHECK(short_range.obstacleCost({60, 50}) == cost::kFree);
  }
}

TEST_CASE("incremental update equals a full rebuild", "[core][costmap]") {
  // The same final inputs, fed step by step (with moves and clearing) or at once, give the
  // same master grid: the bounds logic loses nothing.
  lisn::StaticGeometry scene;
  scene.segments.push_back({Vec2(0.0, 7.0), Vec2(9.0, 7.0)});
  scene.polygons.push_back({Vec2(7, 1), Vec2(8, 1), Vec2(8, 2), Vec2(7, 2)});
  LayeredCostmap stepwise(tenByTen(), scene);
  std::mt19937 rng(42);
  std::uniform_int_distribution<int> coord(5, 95);  // only used to pick cells; values compared, not printed
  std::vector<Vec2> scan;
  const Vec2 sensor(5.0, 5.0);
  for (int step = 0; step < 30; ++step) {
    scan.clear();
    for (int k = 0; k < 40; ++k) scan.emplace_back(coord(rng) * 0.1, coord(rng) * 0.1);
    stepwise.updateScan(sensor, scan, 30.0);
    stepwise.social().setEntity({.id = step % 4, .position = Vec2(coord(rng) * 0.1, coord(rng) * 0.1),
                                 .cost_value = 200, .inflation_radius = 1.2, .decay_rate = 1.5});
    stepwise.update();
  }
  LayeredCostmap at_once(tenByTen(), scene);
  // Rebuild from the last scan alone is not equivalent (earlier marks outside the last
  // beams persist), so replay the same scans without intermediate updates instead.
  std::mt19937 rng2(42);
  for (int step = 0; step < 30; ++step) {
    scan.clear();
    for (int k = 0; k < 40; ++k) scan.emplace_back(coord(rng2) * 0.1, coord(rng2) * 0.1);
    at_once.updateScan(sensor, scan, 30.0);
    at_once.social().setEntity({.id = step % 4, .position = Vec2(coord(rng2) * 0.1, coord(rng2) * 0.1),
                                .cost_value = 200, .inflation_radius = 1.2, .decay_rate = 1.5});
  }
  at_once.update();
  // And a brute-force master from the final layer states.
  const auto& g = at_once.geometry();
  std::size_t differences = 0, brute_differences = 0;
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) {
      const Cell c{x, y};
      if (stepwise.cost(c) != at_once.cost(c)) ++differences;
      // Brute force: inflation from the nearest lethal cell (static or LiDAR), then social.
      double nearest = 1e9;
      for (int yy = std::max(0, y - 11); yy <= std::min(g.height - 1, y + 11); ++yy)
        for (int xx = std::max(0, x - 11); xx <= std::min(g.width - 1, x + 11); ++xx) {
          const Cell o{xx, yy};
          if (at_once.staticCost(o) == cost::kLethal || at_once.obstacleCost(o) == cost::kLethal)
            nearest = std::min(nearest, 0.1 * std::hypot(xx - x, yy - y));
        }
      int expected = nearest < 1e8 ? at_once.inflationCost(nearest) : 0;
      expected = std::max<int>(expected, at_once.social().cost(c));
      if (at_once.cost(c) != expected) ++brute_differences;
    }
  CHECK(differences == 0);
  CHECK(brute_differences == 0);
}

TEST_CASE("bad geometry is rejected", "[core][costmap]") {
  CHECK_THROWS_AS(LayeredCostmap(GridGeometry{0.0, Vec2(0, 0), 10, 10}, {}), std::invalid_argument);
  CHECK_THROWS_AS(LayeredCostmap(GridGeometry{0.1, Vec2(0, 0), 0, 10}, {}), std::invalid_argument);
  CHECK_THROWS_AS(LayeredCostmap(tenByTen(), {}, {.inscribed_radius = 1.0, .inflation_radius = 0.5}), std::invalid_argument);
}

TEST_CASE("obstacle layer equals a reference that walks every beam", "[core][costmap]") {
  // The layer skips beams that pass near no mark; a plain reference walks them all. Moving
  // sensor, moving "people" at every distance (some next to the sensor, some scans among the
  // last scan's marks), misses, 720 beams.
  const GridGeometry g = tenByTen();
  LayeredCostmap map(g, {});
  const lisn::ObstacleParams params{};
  std::vector<std::uint8_t> ref(static_cast<std::size_t>(g.width * g.height), cost::kFree);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Vec2> scan(720);
  std::vector<Vec2> people{Vec2(3, 3), Vec2(6, 6), Vec2(5, 2), Vec2(2, 7)};
  std::size_t differences = 0, marked = 0;
  for (int step = 0; step < 60; ++step) {
    // Every fifth scan from a cell corner, with beams through corners (0°, 45°, 90°, …).
    // Every third, where the first person stood: last scan's marks lie next to the sensor.
    Vec2 sensor = step % 5 == 4 ? Vec2(3.0 + 0.1 * (step % 40), 5.0) : Vec2(3.0 + 4.0 * u(rng), 3.0 + 4.0 * u(rng));
    if (step % 3 == 2) {
      sensor = people[0];
      people[0] += Vec2(people[0].x() < 5.0 ? 1.5 : -1.5, 0.0);
    }
    for (Vec2& p : people) p = (p + Vec2(u(rng) - 0.5, u(rng) - 0.5)).cwiseMax(Vec2(0.5, 0.5)).cwiseMin(Vec2(9.5, 9.5));
    for (int k = 0; k < 720; ++k) {
      const double a = -lisn::kPi + k * lisn::kPi / 360.0;
      const Vec2 dir(std::cos(a), std::sin(a));
      double range = 30.0;  // a miss
      for (const Vec2& p : people) {  // the first person (radius 0.25) along the beam
        const double along = (p - sensor).dot(dir), off = std::abs(dir.x() * (p - sensor).y() - dir.y() * (p - sensor).x());
        if (along > 0 && off < 0.25) range = std::min(range, along - std::sqrt(0.0625 - off * off));
      }
      if (range == 30.0 && u(rng) < 0.5) range = 2.0 + 6.0 * u(rng);  // some far returns
      scan[static_cast<std::size_t>(k)] = sensor + range * dir;
    }
    map.updateScan(sensor, scan, 30.0);
    // The reference: clear along every beam (not its own hit cell), then mark.
    for (const Vec2& p : scan) {
      const Vec2 d = p - sensor;
      const double len = d.norm();
      const bool hit = len < 30.0 - 1e-6;
      const Vec2 end = sensor + d * (std::min(len, params.raytrace_max_range) / len);
      const Cell hit_cell = g.cellOf(p);
      lisn::forEachCellOnSegment(g, sensor, end, [&](Cell c) {
        if (g.contains(c) && !(hit && c == hit_cell)) ref[g.index(c)] = cost::kFree;
      });
    }
    for (const Vec2& p : scan) {
      const double len = (p - sensor).norm();
      if (len >= 30.0 - 1e-6 || len > params.obstacle_max_range) continue;
      if (const auto c = g.worldToCell(p)) ref[g.index(*c)] = cost::kLethal;
    }
    for (int y = 0; y < g.height; ++y)
      for (int x = 0; x < g.width; ++x) {
        differences += map.obstacleCost({x, y}) != ref[g.index({x, y})];
        marked += ref[g.index({x, y})] == cost::kLethal;
      }
  }
  CHECK(marked > 1000);  // the comparison saw marks, not an empty grid
  CHECK(differences == 0);
}

TEST_CASE("an offset stamp raises cells by its table of squared offsets, clipped to the box", "[core][costmap]") {
  // Radius 2, table by dx² + dy²: 0 → 9, 1 → 7, 2 → 5, 4 → 3; 5 and beyond are past its end.
  const std::vector<std::uint8_t> table{9, 7, 5, 1, 3};
  const lisn::OffsetStamp stamp(2, table);
  const GridGeometry g{1.0, Vec2(0, 0), 6, 5};
  std::vector<std::uint8_t> grid(g.cellCount(), 4);  // everything starts at 4
  // Centred on (1, 1), applied in x ∈ [0, 5], y ∈ [1, 4]: the row y = 0 is outside the box.
  stamp.maxInto(grid, g, Cell{1, 1}, CellBounds{0, 1, 5, 4});
  const auto at = [&](int x, int y) { return static_cast<int>(grid[g.index({x, y})]); };
  CHECK(at(1, 1) == 9);
  CHECK(at(0, 1) == 7);
  CHECK(at(2, 1) == 7);
  CHECK(at(1, 2) == 7);
  CHECK(at(2, 2) == 5);
  CHECK(at(0, 2) == 5);
  CHECK(at(3, 1) == 4);  // offset (2, 0): table[4] = 3 < 4, the max keeps 4
  CHECK(at(1, 3) == 4);  // offset (0, 2): the same
  CHECK(at(3, 2) == 4);  // offset (2, 1): k = 5, past the table
  CHECK(at(1, 0) == 4);  // outside the box
  CHECK(at(4, 1) == 4);  // outside the stamp
  CHECK(at(1, 4) == 4);
}

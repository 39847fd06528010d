// SPDX-License-Identifier: Apache-2.0
// The simulator's parts on small hand-made scenes: ray casts, visibility, pedestrians and
// their routes, contacts, the robot's limits; then episodes: determinism (also across
// threads), modulation timing, and one plain-SFM scenario per LISN task.
#include "lisn/core/random.hpp"
#include "lisn/modulation/rules.hpp"
#include "lisn/sim/bench.hpp"
#include "lisn/sim/camera.hpp"
#include "lisn/sim/episode.hpp"
#include "lisn/sim/plots.hpp"
#include "lisn/sim/results.hpp"
#include "lisn/sim/task_loader.hpp"
#include "lisn/sim/world.hpp"
#include "scenes.hpp"
#include "../sim/src/ray_index.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <bit>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <thread>

using Catch::Matchers::WithinAbs;
using lisn::Vec2;
using namespace lisn::sim;

namespace {

using testing::boxScene;

PedestrianSpec walker(std::string name, Vec2 start, std::vector<Waypoint> route, RouteMode mode) {
  PedestrianSpec p;
  p.name = std::move(name);
  p.type = "visitor";
  p.start = start;
  p.route = std::move(route);
  p.mode = mode;
  return p;
}

}  // namespace

TEST_CASE("a ray cast against a known wall gives the known range", "[sim]") {
  const Scene scene = boxScene();
  World world(scene, {Vec2(0, 0), 0.0}, {}, WorldConfig{}, 1);
  // Straight ahead the wall at x = 5 is 5 m away (Box2D computes in float: ~1e-6 relative).
  CHECK_THAT(world.castRay(Vec2(0, 0), 0.0, 30.0, true), WithinAbs(5.0, 1e-5));
  // At 45° the ray reaches x = 5 at y = 5, the wall's end: 5√2.
  CHECK_THAT(world.castRay(Vec2(0, 0), lisn::kPi / 4 - 1e-4, 30.0, true), WithinAbs(5.0 * std::sqrt(2.0) / std::cos(1e-4), 1e-3));
  // Backwards, the outer wall at x = −10.
  CHECK_THAT(world.castRay(Vec2(0, 0), lisn::kPi, 30.0, true), WithinAbs(10.0, 1e-5));
  // Nothing within 3 m: the range.
  CHECK(world.castRay(Vec2(0, 0), 0.0, 3.0, true) == 3.0);

  SECTION("the LiDAR's middle beam of 721 over 270° looks straight ahead") {
    WorldConfig cfg;
    cfg.lidar.beams = 721;
    World w(scene, {Vec2(0, 0), 0.0}, {}, cfg, 1);
    LidarScan scan;
    w.scan(scan);
    REQUIRE(scan.ranges.size() == 721);
    CHECK_THAT(scan.ranges[360], WithinAbs(5.0, 1e-4));
    CHECK_THAT(scan.points[360].x(), WithinAbs(5.0, 1e-4));
    // The first beam looks 135° to the right: towards (−1, −1)/√2, it meets y = −10 at 10√2.
    CHECK_THAT(scan.ranges[0], WithinAbs(10.0 * std::sqrt(2.0), 1e-3));
  }
  SECTION("seeded noise is reproducible and dropout returns the range") {
    WorldConfig cfg;
    cfg.lidar.noise_sd_m = 0.05;
    cfg.lidar.dropout = 0.5;
    World a(scene, {Vec2(0, 0), 0.0}, {}, cfg, 9), b(scene, {Vec2(0, 0), 0.0}, {}, cfg, 9);
    LidarScan sa, sb;
    a.scan(sa);
    b.scan(sb);
    CHECK(sa.ranges == sb.ranges);
    const auto dropped = std::count(sa.ranges.begin(), sa.ranges.end(), 30.0f);
    CHECK(dropped > 250);  // about half of 720
    CHECK(dropped < 470);
  }
}

TEST_CASE("line of sight and occlusion by walls, not by people", "[sim]") {
  const Scene scene = boxScene();
  const std::vector<PedestrianSpec> peds{walker("Visitor_1", Vec2(7, 0), {}, RouteMode::kLoop),
                                         walker("Visitor_2", Vec2(2, 0), {}, RouteMode::kLoop)};
  World world(scene, {Vec2(0, 0), 0.0}, peds, WorldConfig{}, 1);
  CHECK_FALSE(world.lineOfSight(Vec2(0, 0), Vec2(7, 0)));  // behind the wall
  CHECK(world.lineOfSight(Vec2(0, 0), Vec2(2, 0)));
  CHECK(world.lineOfSight(Vec2(0, 0), Vec2(0, 7)));
  // A ray that includes people stops at Visitor_2's surface (2 − 0.3); without people, the wall.
  CHECK_THAT(world.castRay(Vec2(0, 0), 0.0, 30.0, true), WithinAbs(1.7, 1e-4));
  CHECK_THAT(world.castRay(Vec2(0, 0), 0.0, 30.0, false), WithinAbs(5.0, 1e-4));
}

TEST_CASE("a pedestrian reaches its waypoints in order", "[sim]") {
  const Scene scene = boxScene();
  const std::vector<Waypoint> route{{Vec2(-6, 0), 0.3, 0.0}, {Vec2(-6, 6), 0.3, 1.0}, {Vec2(0, 6), 0.3, 0.0}};
  const std::vector<PedestrianSpec> peds{walker("Visitor_1", Vec2(0, -6), route, RouteMode::kOnce)};
  World world(scene, {Vec2(8, 8), 0.0}, peds, WorldConfig{}, 1);
  std::vector<std::size_t> order{world.pedestrians()[0].waypoint};
  double waited = 0.0;
  for (int i = 0; i < 50 * 60 && !world.pedestrians()[0].finished; ++i) {
    world.step();
    const auto& p = world.pedestrians()[0];
    if (p.waypoint != order.back()) order.push_back(p.waypoint);
    if (p.waiting_s > 0.0) waited += 0.02;
  }
  const auto& p = world.pedestrians()[0];
  CHECK(p.finished);
  CHECK(order == std::vector<std::size_t>{0, 1, 2});
  CHECK((p.position - Vec2(0, 6)).norm() <= 0.3 + 0.05);
  CHECK_THAT(waited, WithinAbs(1.0, 0.05));  // the 1 s wait at the second waypoint

  SECTION("loop and ping-pong modes") {
    const std::vector<Waypoint> two{{Vec2(-6, 0), 0.4, 0.0}, {Vec2(-6, 4), 0.4, 0.0}, {Vec2(-2, 4), 0.4, 0.0}};
    const std::vector<PedestrianSpec> ps{walker("Visitor_1", Vec2(-2, 0), two, RouteMode::kLoop),
                                         walker("Visitor_2", Vec2(-2, -8), two, RouteMode::kPingPong)};
    World w(scene, {Vec2(8, 8), 0.0}, ps, WorldConfig{}, 1);
    std::vector<std::size_t> loop{0}, pingpong{0};
    for (int i = 0; i < 50 * 60; ++i) {
      w.step();
      if (w.pedestrians()[0].waypoint != loop.back()) loop.push_back(w.pedestrians()[0].waypoint);
      if (w.pedestrians()[1].waypoint != pingpong.back()) pingpong.push_back(w.pedestrians()[1].waypoint);
    }
    REQUIRE(loop.size() >= 5);
    CHECK(std::vector<std::size_t>(loop.begin(), loop.begin() + 5) == std::vector<std::size_t>{0, 1, 2, 0, 1});
    REQUIRE(pingpong.size() >= 5);
    CHECK(std::vector<std::size_t>(pingpong.begin(), pingpong.begin() + 5) == std::vector<std::size_t>{0, 1, 2, 1, 0});
  }
}

TEST_CASE("a collision is recorded once per contact", "[sim]") {
  const Scene scene = boxScene();
  World world(scene, {Vec2(3, 0), 0.0}, {}, WorldConfig{}, 1);
  world.setCommand(1.0, 0.0);  // into the wall at x = 5
  for (int i = 0; i < 150; ++i) world.step();  // 3 s: touching most of the time
  REQUIRE(world.collisions().size() == 1);
  CHECK(world.collisions()[0].kind == lisn::CollisionEvent::Kind::kObstacle);
  CHECK(world.collisions()[0].other_name == "wall");
  CHECK(world.robot().pose.position.x() < 5.0 - 0.267 + 0.01);  // never through the wall
  world.setCommand(-1.0, 0.0);
  for (int i = 0; i < 50; ++i) world.step();
  CHECK(world.activeContacts() == 0);
  world.setCommand(1.0, 0.0);
  for (int i = 0; i < 100; ++i) world.step();
  CHECK(world.collisions().size() == 2);  // a second, separate contact

  SECTION("robot–person contacts name the person") {
    const std::vector<PedestrianSpec> peds{walker("Nurse_1", Vec2(0, 0), {}, RouteMode::kLoop)};
    World w(scene, {Vec2(-3, 0), 0.0}, peds, WorldConfig{}, 1);
    w.setCommand(1.5, 0.0);
    for (int i = 0; i < 150; ++i) w.step();
    REQUIRE_FALSE(w.collisions().empty());
    CHECK(w.collisions()[0].kind == lisn::CollisionEvent::Kind::kPerson);
    CHECK(w.collisions()[0].other_name == "Nurse_1");
  }
}

TEST_CASE("the robot's hardware limits win", "[sim]") {
  const Scene scene = boxScene();
  World world(scene, {Vec2(-8, -8), 0.0}, {}, WorldConfig{}, 1);
  world.setCommand(10.0, 10.0);  // clamped to 2 m/s and 4 rad/s, reached under 4 m/s² and 8 rad/s²
  for (int i = 0; i < 5; ++i) world.step();  // 0.1 s
  CHECK_THAT(world.robot().angular_velocity, WithinAbs(0.8, 1e-4));
  for (int i = 0; i < 100; ++i) world.step();
  CHECK_THAT(world.robot().angular_velocity, WithinAbs(4.0, 1e-4));
  CHECK(std::abs(world.robot().linear_velocity) <= 2.0 + 1e-4);
  world.setCommand(std::nan(""), 1.0);  // a NaN command is a stop, not a NaN pose
  for (int i = 0; i < 100; ++i) world.step();
  CHECK(std::isfinite(world.robot().pose.position.x()));
  CHECK_THAT(world.robot().linear_velocity, WithinAbs(0.0, 1e-4));
}

TEST_CASE("the five LISN tasks load", "[sim][tasks]") {
  for (const char* name : kLisnTasks) {
    INFO(name);
    const Task t = findTask(name);
    CHECK(t.name == name);
    CHECK(t.scenarios.size() >= 3);
    CHECK(t.repeats >= 5);
    CHECK(t.repeats <= 9);
    CHECK_FALSE(t.instruction.empty());
    for (const Scenario& s : t.scenarios) CHECK(s.pedestrians.size() >= 2);  // pedestrian avoidance in every scenario
  }
  const Task careful = findTask("forklift_careful");
  int zones = 0;
  for (const auto& r : careful.scene.regions) zones += r.category == "storage";
  CHECK(zones == 5);
  const Task pub = findTask("public_area");
  CHECK(pub.scenarios.size() == 9);
  CHECK_THROWS_WITH(findTask("follow_nurse"), Catch::Matchers::Contains("unknown task 'follow_nurse'") &&
                                                 Catch::Matchers::Contains("follow_doctor"));
}

TEST_CASE("episodes are deterministic, also on two threads at once", "[sim][determinism]") {
  const Task task = findTask("public_area");
  EpisodeConfig cfg;
  cfg.max_time_s = 20.0;
  const std::string a = episodeJson(runEpisode(task, 0, 0, 7, nullptr, cfg));
  const std::string b = episodeJson(runEpisode(task, 0, 0, 7, nullptr, cfg));
  CHECK(a == b);
  CHECK(a.size() > 10000);
  const std::string other_seed = episodeJson(runEpisode(task, 0, 0, 8, nullptr, cfg));
  CHECK(other_seed != a);  // the seed changes the initial conditions

  const Task warehouse = findTask("forklift_hurry");
  const std::string w_serial = episodeJson(runEpisode(warehouse, 1, 2, 7, nullptr, cfg));
  std::string t1, t2;
  std::thread th1([&] { t1 = episodeJson(runEpisode(task, 0, 0, 7, nullptr, cfg)); });
  std::thread th2([&] { t2 = episodeJson(runEpisode(warehouse, 1, 2, 7, nullptr, cfg)); });
  th1.join();
  th2.join();
  CHECK(t1 == a);
  CHECK(t2 == w_serial);
}

TEST_CASE("an episode's results and views do not depend on what its thread ran before", "[sim][determinism]") {
  // Each thread keeps its last episode's camera frame for its next: the frame must decide
  // nothing. The same episode on a fresh thread, and after episodes of another scene with
  // and without colour, gives the same results and the same views, byte for byte.
  const Task desk = findTask("reception_desk"), warehouse = findTask("forklift_careful");
  EpisodeConfig views_cfg;
  views_cfg.max_time_s = 12.0;  // requests at t = 0 and t = 10
  views_cfg.keep_views = true;
  EpisodeConfig depth_cfg = views_cfg;
  depth_cfg.keep_views = false;
  const auto run = [](const Task& task, const EpisodeConfig& cfg) {
    lisn::RuleBasedModulator rules;
    return runEpisode(task, 0, 0, 3, &rules, cfg);
  };
  EpisodeResult fresh, after_others;
  std::thread([&] { fresh = run(desk, views_cfg); }).join();
  std::thread([&] {
    (void)run(desk, depth_cfg);
    (void)run(warehouse, depth_cfg);
    (void)run(warehouse, views_cfg);  // its last frame, colour and all, is the next one's first
    after_others = run(desk, views_cfg);
  }).join();
  REQUIRE(fresh.views.size() == 2);
  REQUIRE(after_others.views.size() == 2);
  for (std::size_t k = 0; k < fresh.views.size(); ++k) {
    CHECK(fresh.views[k].t == after_others.views[k].t);
    CHECK(fresh.views[k].jpeg == after_others.views[k].jpeg);
  }
  CHECK(episodeJson(fresh) == episodeJson(after_others));
}

TEST_CASE("repeats randomise the initial conditions within the task's bounds", "[sim]") {
  const Task task = findTask("reception_desk");
  const Scenario& s = task.scenarios[0];
  const auto a = randomizeInitialConditions(task, s, episodeSeed(task, 0, 0, 0), 0.267);
  const auto b = randomizeInitialConditions(task, s, episodeSeed(task, 0, 1, 0), 0.267);
  CHECK((a.robot_start.position - b.robot_start.position).norm() > 1e-6);
  for (const auto* ic : {&a, &b}) {
    CHECK((ic->robot_start.position - s.robot_start.position).norm() <= task.randomization.start_xy_m + 1e-12);
    CHECK(std::abs(lisn::wrapAngle(ic->robot_start.yaw - s.robot_start.yaw)) <= task.randomization.start_yaw_rad + 1e-12);
    for (std::size_t i = 0; i < s.pedestrians.size(); ++i) {
      CHECK((ic->pedestrians[i].start - s.pedestrians[i].start).norm() <= task.randomization.pedestrian_start_offset_m + 1e-12);
      CHECK(std::abs(ic->pedestrians[i].speed / s.pedestrians[i].speed - 1.0) <= task.randomization.pedestrian_speed_frac + 1e-12);
    }
  }
}

TEST_CASE("a modulation applies at request time + latency, and changes the motion", "[sim]") {
  const Task task = findTask("reception_desk");
  lisn::Modulation slow;
  slow.params = {{"max_lin_vel", 0.3}, {"no_such_param", 1.0}};
  lisn::FixedModulator modulator(slow);
  EpisodeConfig cfg;
  cfg.max_time_s = 15.0;
  cfg.latency.seconds = 2.0;
  cfg.use_scenario_goal = true;  // the fixed modulation sets no goal
  const EpisodeResult r = runEpisode(task, 0, 0, 0, &modulator, cfg);
  REQUIRE(r.modulations.size() == 2);  // requests at t = 0 (the fixed one) and t = 10 (empty)
  CHECK(r.modulations[0].requested_at_s == 0.0);
  CHECK_THAT(r.modulations[0].applied_at_s, WithinAbs(2.0, 1e-9));  // at the control tick at 2.0 s
  CHECK(r.modulations[0].summary == "max_lin_vel=0.3");
  REQUIRE(r.modulations[0].notes.size() == 1);
  CHECK_THAT(r.modulations[0].notes[0], Catch::Matchers::Contains("unknown controller parameter 'no_such_param'"));
  // Before 2 s the robot may reach its 2 m/s; from 3 s on (deceleration done) it keeps ≤ 0.3.
  double before = 0.0, after = 0.0;
  for (std::size_t i = 0; i < r.record.t.size(); ++i) {
    if (r.record.t[i] < 2.0) before = std::max(before, r.record.linear_velocity[i]);
    if (r.record.t[i] >= 3.0) after = std::max(after, r.record.linear_velocity[i]);
  }
  CHECK(before > 0.8);
  CHECK(after <= 0.3 + 1e-3);
}

TEST_CASE("every task's scenarios run to an end with the plain SFM fast loop", "[sim][tasks]") {
  for (const char* name : kLisnTasks) {
    const Task task = findTask(name);
    for (std::size_t s = 0; s < task.scenarios.size(); s += 2) {  // first and third (and so on)
      INFO(name << " scenario " << s + 1);
      const EpisodeResult r = runEpisode(task, s, 0, 0, nullptr);
      CHECK((r.end_reason == "goal_reached" || r.end_reason == "timeout" || r.end_reason == "collisions"));
      CHECK(r.record.t.size() >= 2);
      CHECK(r.sim_time_s <= task.success.timeout_s + 1e-9);
      CHECK(std::isfinite(r.metrics.path_smoothness));
      CHECK(r.metrics.path_length_m > 0.5);  // it moved
    }
  }
}

TEST_CASE("pedestrian social range: a neighbour grid that changes nothing within range", "[sim]") {
  // A crowd of 60 with routes and two groups, in the open box: a range beyond every distance
  // gives, through the grid, exactly what all pairs give; a 5 m range gives something else.
  const Scene scene = testing::boxScene();
  std::vector<PedestrianSpec> crowd;
  lisn::Rng rng(3);
  for (int i = 0; i < 60; ++i) {
    const Vec2 a(rng.uniform(-9, 4), rng.uniform(-9, 9)), b(rng.uniform(-9, 4), rng.uniform(-9, 9));
    PedestrianSpec p = walker("Visitor_" + std::to_string(i + 1), a, {{b, 0.5, 0.0}, {a, 0.5, 0.0}}, RouteMode::kLoop);
    p.group = i < 6 ? i % 2 : -1;
    crowd.push_back(p);
  }
  auto run = [&](double range) {
    WorldConfig cfg;
    cfg.pedestrian_social_range_m = range;
    World w(scene, {Vec2(-9.5, -9.5), 0.0}, crowd, cfg, 1);
    for (int k = 0; k < 150; ++k) w.step();
    std::vector<Vec2> out;
    for (const PedestrianState& p : w.pedestrians()) out.push_back(p.position);
    return out;
  };
  const auto all_pairs = run(std::numeric_limits<double>::infinity());
  const auto grid_everything = run(100.0);
  const auto grid_5m = run(5.0);
  REQUIRE(all_pairs.size() == 60);
  CHECK(all_pairs == grid_everything);  // bit for bit
  CHECK(all_pairs != grid_5m);

  // Two people standing 6 m apart: with a 5 m range neither moves; with all pairs both do.
  const std::vector<PedestrianSpec> two{walker("Visitor_1", Vec2(-6, 0), {}, RouteMode::kLoop),
                                        walker("Visitor_2", Vec2(0, 0), {}, RouteMode::kLoop)};
  for (const double range : {5.0, std::numeric_limits<double>::infinity()}) {
    WorldConfig cfg;
    cfg.pedestrian_social_range_m = range;
    World w(scene, {Vec2(-9, 9), 0.0}, two, cfg, 1);
    w.step();
    const double speed = w.pedestrians()[0].velocity.norm();
    if (std::isfinite(range)) CHECK(speed == 0.0);
    else CHECK(speed > 0.0);
  }
}

TEST_CASE("the LiDAR's inline edge test gives b2EdgeShape::RayCast's fractions bit for bit", "[sim][lidar]") {
  lisn::Rng rng(11);
  const auto coord = [&](double half) { return static_cast<float>(rng.uniform(-half, half)); };
  std::size_t hits = 0, cases = 0, mismatches = 0;
  for (int e = 0; e < 400; ++e) {
    b2EdgeShape shape;
    const b2Vec2 v1(coord(10), coord(10));
    // Long, short, axis-aligned and degenerate (shorter than b2_epsilon) edges.
    b2Vec2 v2 = e % 4 == 0 ? b2Vec2(coord(10), v1.y) : (e % 7 == 0 ? v1 + b2Vec2(1e-7f, 0.0f) : b2Vec2(coord(10), coord(10)));
    if (e % 5 == 0) shape.SetOneSided(v1, v1, v2, v2); else shape.SetTwoSided(v1, v2);
    b2Transform xf;
    if (e % 3 == 0) xf.SetIdentity(); else xf.Set(b2Vec2(coord(5), coord(5)), coord(3));
    const auto edge = lisn::sim::detail::RayIndex::Edge::of(shape);
    for (int r = 0; r < 500; ++r) {
      b2RayCastInput in;
      in.p1 = b2Vec2(coord(15), coord(15));
      // Rays at random, to the ends and the middle of the edge (in the world), and along it.
      const b2Vec2 w1 = b2Mul(xf, v1), w2 = b2Mul(xf, v2);
      switch (r % 5) {
        case 0: in.p2 = b2Vec2(coord(15), coord(15)); break;
        case 1: in.p2 = in.p1 + 1.5f * (w1 - in.p1); break;
        case 2: in.p2 = in.p1 + 1.5f * (w2 - in.p1); break;
        case 3: in.p2 = in.p1 + 2.0f * (0.5f * (w1 + w2) - in.p1); break;
        default: in.p1 = w1 - 0.5f * (w2 - w1); in.p2 = w2 + b2Vec2(coord(1e-3), coord(1e-3)); break;
      }
      in.maxFraction = 1.0f;
      b2RayCastOutput out;
      const bool box2d = shape.RayCast(&out, in, xf, 0);
      const b2Vec2 q1 = b2MulT(xf.q, in.p1 - xf.p), q2 = b2MulT(xf.q, in.p2 - xf.p);
      float fraction = -1.0f;
      const bool ours = edge.rayCast(q1, q2 - q1, 1.0f, fraction);
      ++cases;
      if (box2d) ++hits;
      if (box2d != ours || (box2d && std::bit_cast<std::uint32_t>(fraction) != std::bit_cast<std::uint32_t>(out.fraction))) ++mismatches;
    }
  }
  CHECK(cases == 200000);
  CHECK(hits > 40000);  // the cases are not all misses
  CHECK(mismatches == 0);
}

TEST_CASE("a LiDAR scan's beams equal single ray casts bit for bit, in both scenes", "[sim][lidar]") {
  // World::scan tests each beam against the static edges binned by direction for the scan's
  // origin (the fan), and the moving fixtures binned the same way; World::castRay walks the
  // grid and tries every moving fixture. Both must give Box2D's fraction.
  lisn::Rng rng(5);
  std::size_t beams = 0, hits = 0, mismatches = 0, moving_hits = 0, same_pose = 0;
  for (const char* name : {"follow_doctor", "forklift_hurry"}) {
    const Task task = findTask(name);
    const auto ic = randomizeInitialConditions(task, task.scenarios[0], 0, 0.267);
    for (int k = 0; k < 12; ++k) {
      const Vec2 lo = task.scene.bounds_min, hi = task.scene.bounds_max;
      const lisn::Pose2 start{Vec2(rng.uniform(lo.x(), hi.x()), rng.uniform(lo.y(), hi.y())), rng.uniform(-3.1, 3.1)};
      World world(task.scene, start, ic.pedestrians, WorldConfig{}, 1);
      for (int s = 0; s < 20; ++s) world.step();  // people and objects move off their starts
      LidarScan scan;
      // The second scan is from the same pose (the robot stands still while people move): it
      // reuses the first's beams and static hits and casts only the moving fixtures.
      for (int again = 0; again < 2; ++again) {
        if (again) {
          const lisn::Pose2 before = world.robot().pose;
          for (int s = 0; s < 25; ++s) world.step();
          same_pose += world.robot().pose.position == before.position && world.robot().pose.yaw == before.yaw;
        }
        world.scan(scan);
        const LidarSpec& l = world.config().lidar;
        const double step = l.fov_rad / (l.beams - 1), first = scan.origin.yaw - l.fov_rad / 2.0;
        for (int i = 0; i < l.beams; ++i) {
          const double single = world.castRay(scan.origin.position, first + step * i, l.range_m, true);
          ++beams;
          hits += single < l.range_m;
          moving_hits += single < world.castRay(scan.origin.position, first + step * i, l.range_m, false);  // a person
          mismatches += static_cast<float>(single) != scan.ranges[static_cast<std::size_t>(i)];
        }
      }
    }
  }
  CHECK(same_pose >= 12);  // the reuse was exercised
  CHECK(beams == 48u * 720u);
  CHECK(hits > beams / 2);
  CHECK(moving_hits > 600);  // about a thousand beams see a person first
  CHECK(mismatches == 0);
}

TEST_CASE("an episode's trajectory records moving objects and collisions; its plot draws them", "[sim][plots]") {
  // Forklift in Hurry's pallet jack moves: every sample has its pose, and the plot draws its
  // path and ends with its footprint, under a title band, with a legend of what is drawn.
  const auto task = lisn::sim::findTask("forklift_hurry");
  lisn::sim::EpisodeConfig cfg;
  cfg.max_time_s = 3.0;
  const auto r = lisn::sim::runEpisode(task, 0, 0, 0, nullptr, cfg);
  REQUIRE(r.record.objects.size() == task.scene.dynamic_objects.size());
  REQUIRE_FALSE(r.record.objects.empty());
  CHECK(r.record.objects[0].name == task.scene.dynamic_objects[0].name);
  CHECK(r.record.objects[0].poses.size() == r.record.t.size());
  const std::string jsonl = lisn::sim::trajectoryJsonl(r.record);
  CHECK(jsonl.find("\"objects\":{\"" + task.scene.dynamic_objects[0].name + "\":[") != std::string::npos);
  const std::string svg = lisn::sim::episodeSvg(task, r);
  CHECK(svg.find(task.scene.dynamic_objects[0].name + " (moving)") != std::string::npos);
  CHECK(svg.find("success test") != std::string::npos);
  CHECK(svg.find(">5 m</text>") != std::string::npos);
  CHECK(svg.find("<text x='6' y='18'") != std::string::npos);  // the title, above the map's top (y 26)
  // The overview's legend names only the methods that ran.
  const std::vector<lisn::sim::PlottedRun> runs{{"modulator", lisn::sim::plottedPath(r.record)}};
  const std::string overview = lisn::sim::overviewSvg(task, runs);
  CHECK(overview.find(">modulator</text>") != std::string::npos);
  CHECK(overview.find(">vlm_nav</text>") == std::string::npos);
  CHECK(overview.find("(1 episode)") != std::string::npos);
}

TEST_CASE("a collision is written on the trajectory sample at or after it", "[sim]") {
  lisn::EpisodeRecord rec;
  rec.t = {0.0, 0.1, 0.2};
  rec.robot.resize(3);
  rec.linear_velocity.resize(3);
  rec.collisions = {{.t = 0.15, .kind = lisn::CollisionEvent::Kind::kPerson, .other_id = 3, .other_name = "Visitor_1"},
                    {.t = 0.9, .kind = lisn::CollisionEvent::Kind::kObstacle, .other_id = -1, .other_name = "wall"}};
  const std::string jsonl = lisn::sim::trajectoryJsonl(rec);
  std::vector<std::string> lines;
  for (std::size_t at = 0, next; (next = jsonl.find('\n', at)) != std::string::npos; at = next + 1) lines.push_back(jsonl.substr(at, next - at));
  REQUIRE(lines.size() == 3);
  CHECK(lines[0].find("collisions") == std::string::npos);
  CHECK(lines[1].find("collisions") == std::string::npos);
  // 0.15 s lands on the 0.2 s sample; 0.9 s, after the last, on the last.
  CHECK(lines[2].find(R"("collisions":[{"t":0.15,"kind":"person","other":"Visitor_1"},{"t":0.9,"kind":"obstacle","other":"wall"}])") !=
        std::string::npos);
}

TEST_CASE("a trajectory file reads back as the record it was written from, to the millimetre", "[sim]") {
  const auto task = lisn::sim::findTask("forklift_hurry");
  lisn::sim::EpisodeConfig cfg;
  cfg.max_time_s = 4.0;
  const auto r = lisn::sim::runEpisode(task, 0, 0, 0, nullptr, cfg);
  const std::string jsonl = lisn::sim::trajectoryJsonl(r.record);
  const auto dir = std::filesystem::temp_directory_path() / "lisn_test_trajectory_read";
  std::filesystem::create_directories(dir);
  const auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir / name, std::ios::binary) << text;
    return dir / name;
  };
  const lisn::EpisodeRecord back = lisn::sim::readTrajectoryJsonl(write("t.jsonl", jsonl));
  REQUIRE(back.t.size() == r.record.t.size());
  REQUIRE(back.people.size() == r.record.people.size());
  REQUIRE(back.objects.size() == r.record.objects.size());
  for (std::size_t k = 0; k < back.t.size(); ++k) {
    CHECK(std::abs(back.t[k] - r.record.t[k]) <= 5e-4);
    CHECK((back.robot[k].position - r.record.robot[k].position).cwiseAbs().maxCoeff() <= 5e-4 + 1e-12);
    CHECK(std::abs(back.robot[k].yaw - r.record.robot[k].yaw) <= 5e-4 + 1e-12);
    for (std::size_t i = 0; i < back.people.size(); ++i) {
      CHECK(back.people[i].name == r.record.people[i].name);
      CHECK((back.people[i].positions[k] - r.record.people[i].positions[k]).cwiseAbs().maxCoeff() <= 5e-4 + 1e-12);
    }
    CHECK((back.objects[0].poses[k].position - r.record.objects[0].poses[k].position).cwiseAbs().maxCoeff() <= 5e-4 + 1e-12);
  }
  // Written again, the same bytes: the reader loses nothing the file had.
  CHECK(lisn::sim::trajectoryJsonl(back) == jsonl);

  // Damage names the file, the line and the field.
  const std::string second = jsonl.substr(jsonl.find('\n') + 1);
  const auto line2 = [&](const std::string& from, const std::string& to) {
    std::string text = jsonl;
    const auto at = text.find(from, jsonl.find('\n'));
    REQUIRE(at != std::string::npos);
    return write("bad.jsonl", text.replace(at, from.size(), to));
  };
  using Catch::Matchers::Contains;
  CHECK_THROWS_WITH(lisn::sim::readTrajectoryJsonl(line2("\"yaw\":", "\"heading\":")), Contains("bad.jsonl:2: not a trajectory line: no \"yaw\""));
  CHECK_THROWS_WITH(lisn::sim::readTrajectoryJsonl(line2("\"Visitor_1\"", "\"Visitor_9\"")), Contains("bad.jsonl:2: /people/Visitor_9: not on the first line"));
  CHECK_THROWS_WITH(lisn::sim::readTrajectoryJsonl(line2("\"x\":", "\"x\":\"east\",\"was\":")), Contains("bad.jsonl:2: /x: expected a number"));
  CHECK_THROWS_WITH(lisn::sim::readTrajectoryJsonl(write("cut.jsonl", jsonl.substr(0, jsonl.size() / 2))), Contains("cut.jsonl:") && Contains("not JSON"));
  CHECK_THROWS_WITH(lisn::sim::readTrajectoryJsonl(write("empty.jsonl", "")), Contains("empty.jsonl: no sample"));
  CHECK_THROWS_AS(lisn::sim::readTrajectoryJsonl(dir / "none.jsonl"), lisn::sim::UsageError);
  std::filesystem::remove_all(dir);
}

TEST_CASE("a world placed at a recorded sample renders what the stepped world rendered", "[sim][camera]") {
  // Forklift in Hurry at 4.9 s: the robot, four people and the moving pallet jack. A second
  // world, of the same people anywhere, placed at the record's sample of that time draws the
  // same camera frame, pixel for pixel, depth and ids too. (An episode records a tick's sample
  // at the start of the next step(): after 49 steps the world is at 4.9 s, after 50 the record
  // holds 4.9 s's sample.)
  const auto task = lisn::sim::findTask("forklift_hurry");
  lisn::sim::EpisodeConfig cfg;
  cfg.max_time_s = 30.0;
  lisn::sim::Episode ep(task, 0, 0, 0, nullptr, cfg);
  for (int i = 0; i < 49; ++i) REQUIRE(ep.step());
  const Renderer renderer(task.scene);
  CameraFrame stepped, replayed;
  renderer.renderCamera(ep.world(), CameraSpec{}, stepped);
  const lisn::Pose2 robot_then = ep.world().robot().pose, object_then = ep.world().dynamicObjects()[0].pose;
  REQUIRE(ep.step());
  std::vector<PedestrianSpec> specs;
  for (const PedestrianState& p : ep.world().pedestrians()) specs.push_back(*p.spec);
  World placed(task.scene, {Vec2(0, 0), 0.0}, specs, WorldConfig{}, 99);
  const lisn::EpisodeRecord& rec = ep.record();
  REQUIRE(rec.t.size() == 50);
  CHECK_THAT(rec.t.back(), WithinAbs(4.9, 1e-9));
  placed.placeAt(rec, rec.t.size() - 1);
  CHECK(placed.time() == rec.t.back());
  CHECK(placed.robot().pose.position == robot_then.position);
  CHECK(placed.dynamicObjects()[0].pose.position == object_then.position);
  renderer.renderCamera(placed, CameraSpec{}, replayed);
  CHECK(stepped.image.rgb == replayed.image.rgb);
  CHECK(stepped.depth == replayed.depth);
  CHECK(stepped.instance == replayed.instance);
  // A walking person faces the way it walks: towards the next sample (here, from the one before).
  const lisn::PersonTrack& walker = *std::max_element(rec.people.begin(), rec.people.end(), [&](const auto& a, const auto& b) {
    const std::size_t n = rec.t.size() - 1;
    return (a.positions[n] - a.positions[n - 1]).norm() < (b.positions[n] - b.positions[n - 1]).norm();
  });
  const std::size_t n = rec.t.size() - 1;
  const Vec2 step = walker.positions[n] - walker.positions[n - 1];
  REQUIRE(step.norm() > 0.05);
  const auto it = std::find_if(placed.pedestrians().begin(), placed.pedestrians().end(), [&](const auto& p) { return p.spec->name == walker.name; });
  REQUIRE(it != placed.pedestrians().end());
  CHECK_THAT(it->yaw, WithinAbs(std::atan2(step.y(), step.x()), 1e-12));
  // The record of another scenario is refused: other people, or the same number with a name
  // this one lacks, or an object the scene does not move.
  World other(task.scene, {Vec2(0, 0), 0.0}, std::span(specs).first(specs.size() - 1), WorldConfig{}, 1);
  CHECK_THROWS_WITH(other.placeAt(rec, 0), Catch::Matchers::Contains("a record of another scenario"));
  lisn::EpisodeRecord renamed = rec;
  renamed.people.back().name = "Visitor_9";
  CHECK_THROWS_WITH(placed.placeAt(renamed, 0), Catch::Matchers::Contains("'Visitor_9', who is not in this world's scenario"));
  renamed = rec;
  renamed.objects[0].name = "forklift_9";
  CHECK_THROWS_WITH(placed.placeAt(renamed, 0), Catch::Matchers::Contains("'forklift_9', which this scene does not move"));
  CHECK_THROWS_WITH(placed.placeAt(rec, rec.t.size()), Catch::Matchers::Contains("sample " + std::to_string(rec.t.size())));
}

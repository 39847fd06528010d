// SPDX-License-Identifier: Apache-2.0
// The navigator's tick allocates nothing in steady state: a costmap update from a 720-beam
// scan, the social layer's entities moving with their tracks, the replanning rule (with
// replans), and the SFM controller's command, counted by a replacement operator new in this
// executable alone. The same Navigator::tick the episode, lisn_perf and lisn_bench_core drive.
#include "lisn/nav/navigator.hpp"
#include "lisn/nav/social_force_loop.hpp"

#include <catch2/catch.hpp>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <vector>

namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};
}  // namespace

void* operator new(std::size_t n) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

using lisn::Vec2;

TEST_CASE("the fast loop allocates nothing in steady state", "[core][alloc]") {
  // A 20 m × 20 m room with a wall across it (a doorway at the top); people walk circles.
  lisn::StaticGeometry room;
  const Vec2 c[4] = {Vec2(0, 0), Vec2(20, 0), Vec2(20, 20), Vec2(0, 20)};
  for (int i = 0; i < 4; ++i) room.segments.push_back({c[i], c[(i + 1) % 4]});
  room.segments.push_back({Vec2(10, 0), Vec2(10, 16)});
  lisn::Navigator nav(lisn::GridGeometry::covering(Vec2(-0.5, -0.5), Vec2(20.5, 20.5), 0.1), room,
                      std::make_unique<lisn::SocialForceLoop>(), {.reserve_people = 32, .reserve_scan_points = 1024});
  std::vector<Vec2> scan(720);
  std::vector<lisn::TrackedPerson> people(20);
  std::vector<lisn::TrackedObject> tracks(20);
  lisn::RobotState robot;
  robot.pose = {Vec2(3, 3), 0.3};
  nav.setGoal({Vec2(17, 3), std::nullopt});
  auto person = [](int k, double t) { return Vec2(5.0 + 0.5 * k * 0.4 + std::cos(t + k), 8.0 + std::sin(t + k)); };
  auto track = [&](double t) {
    for (int k = 0; k < 20; ++k) {
      people[static_cast<std::size_t>(k)] = {k + 1, person(k, t), Vec2(0.1, 0.0)};
      tracks[static_cast<std::size_t>(k)] = {k + 1, person(k, t)};
    }
  };
  {
    lisn::ModulationReply marks;  // social entities on ten of the people
    for (int k = 1; k <= 10; ++k) marks.modulation.entities.push_back({.target_id = k, .label = "person"});
    track(0.0);
    nav.apply(marks, {.robot = robot, .tracks = tracks});
  }
  std::size_t replans = 0;
  auto step = [&](int i) {
    const double t = 0.1 * i;
    for (int b = 0; b < 720; ++b) {  // a return on the nearest wall, or people nearby: analytic
      const double a = robot.pose.yaw + (b - 360) * lisn::kPi / 360.0;
      const Vec2 d(std::cos(a), std::sin(a));
      double r = 30.0;
      for (const auto& [p, q] : room.segments) {
        const Vec2 e = q - p, w = p - robot.pose.position;
        const double den = d.x() * e.y() - d.y() * e.x();
        if (std::abs(den) < 1e-12) continue;
        const double s = (w.x() * e.y() - w.y() * e.x()) / den, u = (w.x() * d.y() - w.y() * d.x()) / den;
        if (s > 0 && u >= 0 && u <= 1) r = std::min(r, s);
      }
      for (int k = 0; k < 4; ++k) {
        const Vec2 rel = person(k, t) - robot.pose.position;
        const double along = rel.dot(d), off = std::abs(d.x() * rel.y() - d.y() * rel.x());
        if (along > 0 && off < 0.25) r = std::min(r, along);
      }
      scan[static_cast<std::size_t>(b)] = robot.pose.position + r * d;
    }
    track(t);
    const lisn::NavCommand cmd =
        nav.tick({.time_s = t, .robot = robot, .scan = {robot.pose.position, scan, 30.0, t}, .people = people, .tracks = tracks});
    replans += cmd.replanned ? 1 : 0;
    // Drive (a unicycle), so that the scan, the costmap and the plan keep changing.
    robot.pose.yaw += cmd.angular * 0.1;
    robot.pose.position += cmd.linear * 0.1 * Vec2(std::cos(robot.pose.yaw), std::sin(robot.pose.yaw));
    robot.linear_velocity = cmd.linear;
    robot.angular_velocity = cmd.angular;
  };
  for (int i = 0; i < 100; ++i) step(i);  // warm-up: buffers grow to their working sizes
  const std::size_t replans_before = replans;
  const Vec2 before = robot.pose.position;
  g_allocations = 0;
  g_counting = true;
  for (int i = 100; i < 300; ++i) step(i);
  g_counting = false;
  CHECK(replans - replans_before >= 15);  // replans happened in the counted window
  CHECK(nav.costmap().social().size() == 10);  // the entities were there to move
  CHECK((robot.pose.position - before).norm() > 1.0);  // and the robot moved
  CHECK(g_allocations.load() == 0);
}

// SPDX-License-Identifier: Apache-2.0
// The fast loop allocates nothing in steady state: a costmap update from a 720-beam scan, the
// social layer's entities moving, the replanning rule (with replans), and the SFM controller's
// command, counted by a replacement operator new in this executable alone.
#include "lisn/core/planner.hpp"
#include "lisn/core/sfm_controller.hpp"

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
  lisn::LayeredCostmap costmap(lisn::GridGeometry::covering(Vec2(-0.5, -0.5), Vec2(20.5, 20.5), 0.1), room);
  for (int k = 1; k <= 10; ++k) costmap.social().setEntity({.id = k, .position = Vec2(2.0 + k, 5.0)});
  lisn::GlobalPlanner planner;
  lisn::SfmController controller;
  controller.reserve(32, 1024);
  std::vector<Vec2> scan(720);
  std::vector<lisn::TrackedPerson> people(20);
  lisn::RobotState robot;
  robot.pose = {Vec2(3, 3), 0.3};
  const Vec2 goal(17, 3);
  auto person = [](int k, double t) { return Vec2(5.0 + 0.5 * k * 0.4 + std::cos(t + k), 8.0 + std::sin(t + k)); };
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
    costmap.updateScan(robot.pose.position, scan, 30.0);
    for (int k = 1; k <= 10; ++k) costmap.social().moveEntity(k, person(k, t));
    costmap.update();
    planner.update(costmap, t, robot.pose.position, goal);
    for (int k = 0; k < 20; ++k) people[static_cast<std::size_t>(k)] = {k + 1, person(k, t), Vec2(0.1, 0.0)};
    lisn::ControllerInput in;
    in.robot = robot;
    in.path = planner.result().path;
    in.people = people;
    in.obstacle_points = scan;
    in.time_s = t;
    const lisn::ControllerCommand cmd = controller.computeCommand(in);
    // Drive (a unicycle), so that the scan, the costmap and the plan keep changing.
    robot.pose.yaw += cmd.angular * 0.1;
    robot.pose.position += cmd.linear * 0.1 * Vec2(std::cos(robot.pose.yaw), std::sin(robot.pose.yaw));
    robot.linear_velocity = cmd.linear;
    robot.angular_velocity = cmd.angular;
  };
  for (int i = 0; i < 100; ++i) step(i);  // warm-up: buffers grow to their working sizes
  const std::size_t plans_before = planner.plans();
  const Vec2 before = robot.pose.position;
  g_allocations = 0;
  g_counting = true;
  for (int i = 100; i < 300; ++i) step(i);
  g_counting = false;
  CHECK(planner.plans() - plans_before >= 15);  // replans happened in the counted window
  CHECK((robot.pose.position - before).norm() > 1.0);  // and the robot moved
  CHECK(g_allocations.load() == 0);
}

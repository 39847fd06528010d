// SPDX-License-Identifier: Apache-2.0
// lisn_bench_core: wall-clock figures for the core's fast-loop stages on a synthetic 50 m ×
// 50 m floor (outer walls, a grid of interior walls with doorways), 720-beam scans cast
// analytically against the walls and 10 walking people, 10 social entities, 20 people in the
// SFM. Prints median and p99 per stage. A benchmark, not a test: nothing here asserts.
//
//   build/dev/tools/lisn_bench_core [--steps N] [--resolution M]
#include <lisn/core/planner.hpp>
#include <lisn/core/sfm_controller.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

namespace {

using lisn::Vec2;
using Clock = std::chrono::steady_clock;

struct Stats {
  std::vector<double> us;
  void add(Clock::duration d) { us.push_back(std::chrono::duration<double, std::micro>(d).count()); }
  double pct(double q) {
    std::sort(us.begin(), us.end());
    return us.empty() ? 0.0 : us[static_cast<std::size_t>(q * static_cast<double>(us.size() - 1))];
  }
};

// Ray–segment intersection distance along the unit direction d from o, or +inf.
double raySegment(const Vec2& o, const Vec2& d, const Vec2& a, const Vec2& b) {
  const Vec2 e = b - a;
  const double denom = d.x() * e.y() - d.y() * e.x();
  if (std::abs(denom) < 1e-12) return 1e300;
  const Vec2 w = a - o;
  const double t = (w.x() * e.y() - w.y() * e.x()) / denom;
  const double s = (w.x() * d.y() - w.y() * d.x()) / denom;
  return (t >= 0.0 && s >= 0.0 && s <= 1.0) ? t : 1e300;
}

double rayCircle(const Vec2& o, const Vec2& d, const Vec2& c, double r) {
  const Vec2 oc = o - c;
  const double b = oc.dot(d), cc = oc.squaredNorm() - r * r, disc = b * b - cc;
  if (disc < 0.0) return 1e300;
  const double t = -b - std::sqrt(disc);
  return t >= 0.0 ? t : 1e300;
}

}  // namespace

int main(int argc, char** argv) {
  int steps = 300;
  double resolution = 0.05;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--steps") && i + 1 < argc) steps = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--resolution") && i + 1 < argc) resolution = std::atof(argv[++i]);
    else {
      std::fprintf(stderr, "usage: %s [--steps N] [--resolution M]\n", argv[0]);
      return 2;
    }
  }

  lisn::StaticGeometry scene;
  auto wall = [&](Vec2 a, Vec2 b) { scene.segments.push_back({a, b}); };
  wall(Vec2(0, 0), Vec2(50, 0)), wall(Vec2(50, 0), Vec2(50, 50)), wall(Vec2(50, 50), Vec2(0, 50)), wall(Vec2(0, 50), Vec2(0, 0));
  for (double x = 10; x < 50; x += 10)  // interior walls every 10 m with 1.5 m doorways
    for (double y = 0; y < 50; y += 10) wall(Vec2(x, y + 1.5), Vec2(x, y + 10));
  for (double y = 10; y < 50; y += 10)
    for (double x = 0; x < 50; x += 10) wall(Vec2(x + 1.5, y), Vec2(x + 10, y));

  const auto t_build = Clock::now();
  lisn::LayeredCostmap map(lisn::GridGeometry::covering(Vec2(0, 0), Vec2(50, 50), resolution), scene);
  const double build_ms = std::chrono::duration<double, std::milli>(Clock::now() - t_build).count();

  std::vector<Vec2> people_pos, people_vel;
  for (int k = 0; k < 20; ++k) {
    people_pos.emplace_back(2.0 + 2.3 * k, 5.0 + (k % 4));
    people_vel.emplace_back(k % 2 ? 0.8 : -0.8, 0.3);
  }
  for (int k = 0; k < 10; ++k)
    map.social().setEntity({.id = k, .position = people_pos[static_cast<std::size_t>(k)], .cost_value = 254,
                            .inflation_radius = 1.0, .decay_rate = 2.7685});

  lisn::SfmController controller;
  controller.reserve(32, 1024);
  lisn::GlobalPlanner planner;
  lisn::AStarPlanner astar;
  lisn::PlanResult plan;
  std::vector<Vec2> scan(720);
  std::vector<lisn::TrackedPerson> tracked(20);
  Stats scan_us, social_us, update_us, control_us, replan_us;
  lisn::RobotState robot{{Vec2(5, 5), 0.3}, 0.8, 0.0};
  const Vec2 goal(45, 45);

  for (int step = 0; step < steps; ++step) {
    const double t = step * 0.1;
    for (std::size_t k = 0; k < people_pos.size(); ++k) {
      people_pos[k] += people_vel[k] * 0.1;
      if (people_pos[k].x() < 1 || people_pos[k].x() > 49) people_vel[k].x() *= -1;
      if (people_pos[k].y() < 1 || people_pos[k].y() > 9) people_vel[k].y() *= -1;
      tracked[k] = {static_cast<int>(k), people_pos[k], people_vel[k]};
    }
    // The scan (analytic ray casts; not timed: it is the simulator's job).
    for (int b = 0; b < 720; ++b) {
      const double angle = robot.pose.yaw - 0.75 * lisn::kPi + b * (1.5 * lisn::kPi / 719.0);
      const Vec2 d = lisn::unitFromAngle(angle);
      double best = 30.0;
      for (const auto& [a, e] : scene.segments) best = std::min(best, raySegment(robot.pose.position, d, a, e));
      for (int k = 0; k < 10; ++k) best = std::min(best, rayCircle(robot.pose.position, d, people_pos[static_cast<std::size_t>(k)], 0.3));
      scan[static_cast<std::size_t>(b)] = robot.pose.position + best * d;
    }
    auto t0 = Clock::now();
    map.updateScan(robot.pose.position, scan, 30.0);
    auto t1 = Clock::now();
    for (int k = 0; k < 10; ++k) map.social().moveEntity(k, people_pos[static_cast<std::size_t>(k)]);
    auto t2 = Clock::now();
    map.update();
    auto t3 = Clock::now();
    planner.update(map, t, robot.pose.position, goal);
    lisn::ControllerInput in;
    in.robot = robot;
    in.path = planner.result().path;
    in.people = tracked;
    in.obstacle_points = scan;
    in.time_s = t;
    auto t4 = Clock::now();
    const auto cmd = controller.computeCommand(in);
    auto t5 = Clock::now();
    scan_us.add(t1 - t0), social_us.add(t2 - t1), update_us.add(t3 - t2), control_us.add(t5 - t4);
    robot.linear_velocity = cmd.linear;
    robot.angular_velocity = cmd.angular;
    robot.pose.position += cmd.linear * 0.1 * robot.pose.heading();
    robot.pose.yaw = lisn::wrapAngle(robot.pose.yaw + cmd.angular * 0.1);
    if (step % 10 == 0) {
      auto r0 = Clock::now();
      astar.plan(map, robot.pose.position, goal, plan);
      replan_us.add(Clock::now() - r0);
    }
  }
  std::printf("lisn_bench_core: 50 m x 50 m at %.3f m (%d x %d cells), %d steps\n", resolution,
              map.geometry().width, map.geometry().height, steps);
  std::printf("  costmap construction (static layer + distance transform): %.2f ms\n", build_ms);
  std::printf("  %-46s %10s %10s\n", "stage", "median us", "p99 us");
  auto row = [](const char* name, Stats& s) { std::printf("  %-46s %10.1f %10.1f\n", name, s.pct(0.5), s.pct(0.99)); };
  row("obstacle layer: 720-beam scan (mark + clear)", scan_us);
  row("social layer: move 10 entities", social_us);
  row("master update (inflation, social, regions)", update_us);
  row("SFM controller step (20 people, 720 points)", control_us);
  row("A* replan to a goal ~57 m away", replan_us);
  return 0;
}

// SPDX-License-Identifier: Apache-2.0
// lisn_bench_core: wall-clock figures for the navigator's tick (lisn::Navigator, the SFM fast
// loop) on a synthetic 50 m × 50 m floor (outer walls, a grid of interior walls with
// doorways), 720-beam scans cast analytically against the walls and 10 walking people, 10
// social entities, 20 people in the SFM; no simulator. Prints median and p99 per stage. A
// benchmark, not a test: nothing here asserts.
//
//   build/dev/tools/lisn_bench_core [--steps N] [--resolution M]
#include <lisn/nav/navigator.hpp>
#include <lisn/nav/social_force_loop.hpp>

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
  lisn::Navigator nav(lisn::GridGeometry::covering(Vec2(0, 0), Vec2(50, 50), resolution), scene,
                      std::make_unique<lisn::SocialForceLoop>(), {.reserve_people = 32, .reserve_scan_points = 1024});
  const double build_ms = std::chrono::duration<double, std::milli>(Clock::now() - t_build).count();

  std::vector<Vec2> people_pos, people_vel;
  for (int k = 0; k < 20; ++k) {
    people_pos.emplace_back(2.0 + 2.3 * k, 5.0 + (k % 4));
    people_vel.emplace_back(k % 2 ? 0.8 : -0.8, 0.3);
  }
  std::vector<lisn::TrackedPerson> tracked(20);
  std::vector<lisn::TrackedObject> tracks(20);
  auto track = [&] {
    for (std::size_t k = 0; k < people_pos.size(); ++k) {
      tracked[k] = {static_cast<int>(k), people_pos[k], people_vel[k]};
      tracks[k] = {static_cast<int>(k), people_pos[k]};
    }
  };
  lisn::RobotState robot{{Vec2(5, 5), 0.3}, 0.8, 0.0};
  {
    lisn::ModulationReply marks;  // social entities on the first ten people
    for (int k = 0; k < 10; ++k) marks.modulation.entities.push_back({.target_id = k, .label = "person"});
    track();
    nav.apply(marks, {.robot = robot, .tracks = tracks});
  }
  const Vec2 goal(45, 45);
  nav.setGoal({goal, std::nullopt});
  lisn::AStarPlanner astar;
  lisn::PlanResult plan;
  std::vector<Vec2> scan(720);
  Stats scan_us, tick_us, tick_replan_us, replan_us;

  for (int step = 0; step < steps; ++step) {
    const double t = step * 0.1;
    for (std::size_t k = 0; k < people_pos.size(); ++k) {
      people_pos[k] += people_vel[k] * 0.1;
      if (people_pos[k].x() < 1 || people_pos[k].x() > 49) people_vel[k].x() *= -1;
      if (people_pos[k].y() < 1 || people_pos[k].y() > 9) people_vel[k].y() *= -1;
    }
    track();
    // The scan (analytic ray casts; not timed: it is the simulator's job).
    for (int b = 0; b < 720; ++b) {
      const double angle = robot.pose.yaw - 0.75 * lisn::kPi + b * (1.5 * lisn::kPi / 719.0);
      const Vec2 d = lisn::unitFromAngle(angle);
      double best = 30.0;
      for (const auto& [a, e] : scene.segments) best = std::min(best, raySegment(robot.pose.position, d, a, e));
      for (int k = 0; k < 10; ++k) best = std::min(best, rayCircle(robot.pose.position, d, people_pos[static_cast<std::size_t>(k)], 0.3));
      scan[static_cast<std::size_t>(b)] = robot.pose.position + best * d;
    }
    const lisn::ScanInput scan_in{robot.pose.position, scan, 30.0, t};
    auto t0 = Clock::now();
    nav.addScan(scan_in);
    auto t1 = Clock::now();
    const auto cmd = nav.tick({.time_s = t, .robot = robot, .scan = scan_in, .people = tracked, .tracks = tracks});
    auto t2 = Clock::now();
    scan_us.add(t1 - t0);
    (cmd.replanned ? tick_replan_us : tick_us).add(t2 - t1);
    robot.linear_velocity = cmd.linear;
    robot.angular_velocity = cmd.angular;
    robot.pose.position += cmd.linear * 0.1 * robot.pose.heading();
    robot.pose.yaw = lisn::wrapAngle(robot.pose.yaw + cmd.angular * 0.1);
    if (step % 10 == 0) {
      auto r0 = Clock::now();
      astar.plan(nav.costmap(), robot.pose.position, goal, plan);
      replan_us.add(Clock::now() - r0);
    }
  }
  const lisn::GridGeometry& g = nav.costmap().geometry();
  std::printf("lisn_bench_core: 50 m x 50 m at %.3f m (%d x %d cells), %d steps\n", resolution,
              g.width, g.height, steps);
  std::printf("  costmap construction (static layer + distance transform): %.2f ms\n", build_ms);
  std::printf("  %-52s %10s %10s\n", "stage", "median us", "p99 us");
  auto row = [](const char* name, Stats& s) { std::printf("  %-52s %10.1f %10.1f\n", name, s.pct(0.5), s.pct(0.99)); };
  row("obstacle layer: 720-beam scan (mark + clear)", scan_us);
  row("rest of the tick, no replan (entities, master, SFM)", tick_us);
  row("rest of the tick, with a replan", tick_replan_us);
  row("A* replan to a goal ~57 m away", replan_us);
  return 0;
}

// SPDX-License-Identifier: Apache-2.0
// lisn_perf: the performance figures of docs/performance.md — median and p99 over repeated
// runs, and the machine they ran on. A benchmark, never a test.
//
//   lisn_perf [--quick] [--json FILE] [--bench PATH-TO-lisn_bench] (--help)
#include <lisn/core/planner.hpp>
#include <lisn/core/random.hpp>
#include <lisn/core/sfm_controller.hpp>
#include <lisn/modulation/rules.hpp>
#include <lisn/nav/navigator.hpp>
#include <lisn/nav/social_force_loop.hpp>
#include <lisn/sim/camera.hpp>
#include <lisn/sim/episode.hpp>
#include <lisn/sim/task_loader.hpp>
#include <lisn/sim/world.hpp>

#include <nlohmann/json.hpp>
#include <sys/resource.h>
#include <sys/utsname.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

namespace {

using WallClock = std::chrono::steady_clock;
using Json = nlohmann::ordered_json;
using namespace lisn;
using namespace lisn::sim;

struct Figure {
  std::vector<double> v;
  void add(double x) { v.push_back(x); }
  double q(double p) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    return v[static_cast<std::size_t>(p * static_cast<double>(v.size() - 1))];
  }
  Json json() { return {{"median", q(0.5)}, {"p99", q(0.99)}, {"n", v.size()}}; }
};

double us(WallClock::duration d) { return std::chrono::duration<double, std::micro>(d).count(); }

std::string machine() {
  utsname u{};
  uname(&u);
  std::string cpu = "unknown cpu";
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("model name", 0) == 0) {
      cpu = line.substr(line.find(':') + 2);
      break;
    }
  return cpu + ", " + std::to_string(std::thread::hardware_concurrency()) + " threads, " + u.sysname + " " + u.release;
}

// 20 walkers across the hospital lobby and hallways.
std::vector<PedestrianSpec> crowd(int n, double x0, double x1, double y0, double y1) {
  std::vector<PedestrianSpec> out;
  Rng rng(7);
  for (int i = 0; i < n; ++i) {
    PedestrianSpec p;
    p.name = "Walker_" + std::to_string(i + 1);
    p.type = "visitor";
    p.start = Vec2(rng.uniform(x0, x1), rng.uniform(y0, y1));
    p.route = {{Vec2(rng.uniform(x0, x1), rng.uniform(y0, y1)), 0.5, 0.0}, {Vec2(rng.uniform(x0, x1), rng.uniform(y0, y1)), 0.5, 0.0}};
    out.push_back(p);
  }
  return out;
}

const char* kHelp = R"(lisn_perf — the performance figures of docs/performance.md

usage: lisn_perf [--quick] [--json FILE] [--bench PATH]

  --quick        fewer repetitions, no full sweep (about a minute)
  --json FILE    also write the figures as JSON to FILE
  --bench PATH   the lisn_bench to time the full sweep with (default: the one beside lisn_perf)
  --help         this text

Runs from any folder; the tasks are found as lisn_bench finds them (docs/tasks.md).
)";

// The lisn_bench installed or built beside this program.
std::string benchBesideMe() {
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::string("lisn_bench") : (self.parent_path() / "lisn_bench").string();
}

#ifdef LISN_PERF_PYTHON
// The lisn package of this lisn_perf: installed beside it (<prefix>/bin → <prefix>/<site>), or
// the build tree's.
std::string pythonPathBesideMe() {
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  const std::filesystem::path installed = self.parent_path().parent_path() / LISN_PERF_PYTHON_SITE;
  if (!ec && std::filesystem::is_directory(installed / "lisn", ec)) return installed.string();
  return LISN_PERF_PYTHON_BUILD_DIR;
}
#endif

}  // namespace

int main(int argc, char** argv) {
  bool quick = false;
  std::string json_file, bench = benchBesideMe();
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::fputs(kHelp, stdout);
      return 0;
    }
    if (a == "--quick") quick = true;
    else if (a == "--json" && i + 1 < argc) json_file = argv[++i];
    else if (a == "--bench" && i + 1 < argc) bench = argv[++i];
    else {
      std::fprintf(stderr, "lisn_perf: unknown or incomplete argument '%s' (see --help)\n", a.c_str());
      return 2;
    }
  }
  Json out;
  out["machine"] = machine();

  // 1. The navigator's tick on the hospital map: 720-beam scan, 10 social entities, 20 people,
  // the SFM fast loop to a goal across the map. Ticks that replanned are counted apart.
  const Task hospital = findTask("follow_doctor");
  const auto people = crowd(20, -11.5, -5.0, -5.5, 5.5);
  World world(hospital.scene, {Vec2(-8, 0), 0.0}, people, WorldConfig{}, 1);
  StaticGeometry geometry;
  for (const Wall& w : hospital.scene.walls) geometry.segments.emplace_back(w.a, w.b);
  for (const SceneObject& o : hospital.scene.objects) geometry.polygons.push_back(o.polygon);
  const GridGeometry grid = GridGeometry::covering(hospital.scene.bounds_min, hospital.scene.bounds_max, 0.1);
  Navigator nav(grid, geometry, std::make_unique<SocialForceLoop>(), {.reserve_people = 32, .reserve_scan_points = 1024});
  nav.setGoal({Vec2(-15, -5), std::nullopt});
  LidarScan scan;
  std::vector<TrackedPerson> tracked;
  std::vector<TrackedObject> tracks;
  auto perceiveAll = [&] {
    tracked.clear();
    tracks.clear();
    for (const PedestrianState& p : world.pedestrians()) {
      tracked.push_back({p.id, p.position, p.velocity});
      tracks.push_back({p.id, p.position});
    }
  };
  {
    ModulationReply entities;  // social entities on the first ten walkers
    for (std::size_t k = 0; k < 10; ++k) entities.modulation.entities.push_back({.target_id = world.pedestrians()[k].id, .label = "person"});
    perceiveAll();
    nav.apply(entities, {.robot = world.robot(), .tracks = tracks});
  }
  Figure step, step_replan, s_scan, replan;
  const int steps = quick ? 300 : 1500;
  for (int i = 0; i < steps; ++i) {
    for (int k = 0; k < 5; ++k) world.step();  // 10 Hz
    world.scan(scan);
    perceiveAll();
    const ScanInput scan_in{scan.origin.position, scan.points, 30.0, scan.time_s};
    const auto t0 = WallClock::now();
    nav.addScan(scan_in);
    const auto t1 = WallClock::now();
    const NavCommand cmd = nav.tick({.time_s = world.time(), .robot = world.robot(), .scan = scan_in, .people = tracked, .tracks = tracks});
    const auto t2 = WallClock::now();
    world.setCommand(cmd.linear, cmd.angular);
    s_scan.add(us(t1 - t0));
    (cmd.replanned ? step_replan : step).add(us(t2 - t0));
  }
  // 2. A* on the full hospital map, corner to corner.
  AStarPlanner astar;
  PlanResult plan;
  for (int i = 0; i < (quick ? 10 : 40); ++i) {
    const auto t0 = WallClock::now();
    astar.plan(nav.costmap(), Vec2(-15, 11), Vec2(3.5, -5), plan);
    replan.add(us(WallClock::now() - t0) / 1000.0);
  }
  out["fast_loop_us"] = step.json();
  out["fast_loop_replanning_us"] = step_replan.json();
  out["fast_loop_stages_us"] = {{"obstacle_layer_scan", s_scan.json()}};
  out["replan_ms"] = replan.json();
  std::printf("machine: %s\n\n%-44s %10s %10s\n", out["machine"].get<std::string>().c_str(), "figure", "median", "p99");
  auto row = [](const char* name, Figure& f, const char* unit) { std::printf("%-44s %8.1f %s %8.1f %s\n", name, f.q(0.5), unit, f.q(0.99), unit); };
  row("navigator tick (ticks without a replan)", step, "us");
  row("navigator tick (ticks that replanned)", step_replan, "us");
  row("  of which obstacle layer: 720-beam scan", s_scan, "us");
  row("A* replan, hospital corner to corner", replan, "ms");

  // 3. Real-time factor per task: every scenario (repeat 0), the modulator with rules, one
  // thread, one Renderer per task as lisn_bench shares it.
  Json rtf = Json::object();
  for (const char* name : kLisnTasks) {
    const Task task = findTask(name);
    const Renderer renderer(task.scene);
    EpisodeConfig cfg;
    cfg.renderer = &renderer;
    Figure f;
    for (int rep = 0; rep < (quick ? 1 : 3); ++rep) {
      double sim = 0.0, wall = 0.0;
      for (std::size_t s = 0; s < task.scenarios.size(); ++s) {
        RuleBasedModulator rules;
        const auto t0 = WallClock::now();
        const auto r = runEpisode(task, s, 0, 0, &rules, cfg);
        wall += std::chrono::duration<double>(WallClock::now() - t0).count();
        sim += r.sim_time_s;
      }
      f.add(sim / wall);
    }
    rtf[name] = f.q(0.5);
    std::printf("%-44s %8.0f x\n", (std::string("real-time factor: ") + name).c_str(), f.q(0.5));
  }
  out["rtf"] = rtf;

  // 4. Crowd scaling in an open hall. Two series: a fixed 60 m × 60 m hall, where density
  // grows with N (so the neighbours per person do too), and a hall that grows with N at one
  // person per 20 m² (a busy lobby), where near-linear cost in N shows.
  const auto hallOf = [](double half) {
    Scene hall;
    hall.name = "hall";
    hall.bounds_min = Vec2(-half - 1, -half - 1);
    hall.bounds_max = Vec2(half + 1, half + 1);
    const Vec2 c[4] = {Vec2(-half, -half), Vec2(half, -half), Vec2(half, half), Vec2(-half, half)};
    for (int i = 0; i < 4; ++i) hall.walls.push_back({c[i], c[(i + 1) % 4]});
    return hall;
  };
  constexpr double kLobbyDensity = 0.05;  // people per m²
  Json crowd_rtf = Json::object(), crowd_step = Json::object(), crowd_rtf_all = Json::object();
  Json crowd_rtf_density = Json::object(), crowd_step_density = Json::object();
  for (int n : {10, 50, 200, 1000}) {
    for (const int series : {0, 1, 2}) {  // fixed hall with the grid, fixed hall all pairs, constant density
      const bool all_pairs = series == 1;
      if (all_pairs && n == 1000 && quick) continue;
      const double half = series == 2 ? 0.5 * std::sqrt(n / kLobbyDensity) : 30.0;
      WorldConfig wc;
      if (!all_pairs) wc.pedestrian_social_range_m = 5.0;
      World w(hallOf(half), {Vec2(0, 0), 0.0}, crowd(n, -half + 2, half - 2, -half + 2, half - 2), wc, 1);
      Figure f;
      const int k_steps = n >= 1000 ? (all_pairs ? 10 : 100) : (quick ? 200 : 500);
      for (int i = 0; i < k_steps; ++i) {
        const auto t0 = WallClock::now();
        w.step();
        f.add(us(WallClock::now() - t0));
      }
      const std::string key = std::to_string(n);
      const double rtf_value = 0.02e6 / f.q(0.5);
      if (series == 0) crowd_rtf[key] = rtf_value, crowd_step[key] = f.json();
      if (series == 1) crowd_rtf_all[key] = rtf_value;
      if (series == 2) crowd_rtf_density[key] = rtf_value, crowd_step_density[key] = f.json();
      const char* label[] = {", 60 m hall, 5 m grid", ", 60 m hall, all pairs", ", 1 per 20 m2, 5 m grid"};
      std::printf("%-44s %8.0f x  (%.0f us per 20 ms step)\n", ("crowd of " + key + label[series]).c_str(), rtf_value, f.q(0.5));
    }
  }
  out["crowd_rtf"] = crowd_rtf;
  out["crowd_rtf_all_pairs"] = crowd_rtf_all;
  out["crowd_step_us"] = crowd_step;
  out["crowd_rtf_constant_density"] = crowd_rtf_density;
  out["crowd_step_us_constant_density"] = crowd_step_density;

  // 5. The full sweep, as a user runs it.
  if (!quick) {
    Json sweep = Json::object();
    double peak_mb = 0.0;
    for (int jobs : {1, 2}) {
      const auto t0 = WallClock::now();
      const pid_t pid = fork();
      if (pid == 0) {
        // The sweep's own tables and progress lines are not this tool's output.
        if (FILE* devnull = std::fopen("/dev/null", "w")) {
          dup2(fileno(devnull), 1);
          dup2(fileno(devnull), 2);
        }
        const std::string j = std::to_string(jobs);
        execl(bench.c_str(), bench.c_str(), "--task", "all", "--method", "all", "--jobs", j.c_str(), static_cast<char*>(nullptr));
        _exit(127);
      }
      int status = 0;
      waitpid(pid, &status, 0);
      const double wall = std::chrono::duration<double>(WallClock::now() - t0).count();
      if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        std::fprintf(stderr, "lisn_perf: %s failed (give its path with --bench)\n", bench.c_str());
        return 3;
      }
      rusage ru{};
      getrusage(RUSAGE_CHILDREN, &ru);
      peak_mb = std::max(peak_mb, static_cast<double>(ru.ru_maxrss) / 1024.0);
      sweep["jobs" + std::to_string(jobs)] = wall;
      std::printf("%-44s %8.1f s\n", ("full sweep, --jobs " + std::to_string(jobs)).c_str(), wall);
    }
    out["sweep_s"] = sweep;
    out["sweep_peak_rss_mb"] = peak_mb;
    std::printf("%-44s %8.1f MB\n", "full sweep, peak RSS", peak_mb);
  }
  // 6. The Python package: env.step beyond the C++ step, and the real-time factor from Python
  // (src/python/lisn/perf.py measures; built without the package, nothing).
#ifdef LISN_PERF_PYTHON
  {
    const std::string figures = (std::filesystem::temp_directory_path() / ("lisn_perf_python_" + std::to_string(getpid()) + ".json")).string();
    std::fflush(stdout);
    const pid_t pid = fork();
    if (pid == 0) {
      setenv("PYTHONPATH", pythonPathBesideMe().c_str(), 1);
      if (quick) execl(LISN_PERF_PYTHON, LISN_PERF_PYTHON, "-m", "lisn.perf", "--quick", "--json", figures.c_str(), static_cast<char*>(nullptr));
      else execl(LISN_PERF_PYTHON, LISN_PERF_PYTHON, "-m", "lisn.perf", "--json", figures.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    int status = 0;
    waitpid(pid, &status, 0);
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
      std::fprintf(stderr, "lisn_perf: %s -m lisn.perf failed (PYTHONPATH %s)\n", LISN_PERF_PYTHON, pythonPathBesideMe().c_str());
      return 3;
    }
    std::ifstream in(figures);
    out["python"] = Json::parse(in);
    std::filesystem::remove(figures);
  }
#endif
  if (!json_file.empty()) std::ofstream(json_file) << out.dump(2) << "\n";
  return 0;
}

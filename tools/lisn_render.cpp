// SPDX-License-Identifier: Apache-2.0
// lisn_render: the first camera frame and the top-down view of a task's scenario, as PNG.
//
//   lisn_render [--task NAME|FILE] [--scenario K] [--out DIR] [--time S]
//   lisn_render --all --out docs/images      (scenario 1 of each of the five tasks)
#include <lisn/sim/camera.hpp>
#include <lisn/sim/episode.hpp>
#include <lisn/sim/task_loader.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <string>
#include <vector>

namespace {

const char* kHelp = R"(lisn_render — the first camera frame and the top-down view of a task's scenario, as PNG

usage:
  lisn_render [--task NAME|FILE] [--scenario K] [--time S] [--out DIR]
  lisn_render --all --out DIR

  --task T       a task name or task file (default follow_doctor)
  --scenario K   its scenario K, 1-based (default 1)
  --time S       simulate S seconds first (default 0)
  --out DIR      where the PNGs go (default .)
  --all          scenario 1 of each of the five LISN tasks
  --help         this text
)";

void render(const lisn::sim::Task& task, std::size_t scenario, double time_s, const std::filesystem::path& out) {
  using namespace lisn::sim;
  const Scenario& sc = task.scenarios.at(scenario);
  const std::uint64_t seed = episodeSeed(task, scenario, 0, 0);
  const InitialConditions ic = randomizeInitialConditions(task, sc, seed, RobotSpec{}.radius);
  World world(task.scene, ic.robot_start, ic.pedestrians, WorldConfig{}, seed);
  for (int i = 0; i < static_cast<int>(time_s / world.config().physics_dt_s); ++i) world.step();
  const Renderer renderer(task.scene);
  CameraFrame frame;
  // Timed over 20 renders of the same frame (the median is printed: a figure, not a test).
  std::vector<double> ms;
  for (int k = 0; k < 20; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    renderer.renderCamera(world, CameraSpec{}, frame);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  TopDownOptions opts;
  opts.camera_fov_rad = CameraSpec{}.fov_rad;
  const Image top = renderer.renderTopDown(world, opts);
  std::filesystem::create_directories(out);
  const std::string base = (out / (task.name + "_s" + std::to_string(scenario + 1))).string();
  writeFile(base + "_camera.png", encodePng(frame.image));
  writeFile(base + "_topdown.png", encodePng(top));
  std::printf("%s_camera.png, %s_topdown.png (camera frame: median %.2f ms over 20 renders)\n", base.c_str(), base.c_str(),
              ms[ms.size() / 2]);
}

}  // namespace

int main(int argc, char** argv) {
  std::string task_name = "follow_doctor", out = ".";
  int scenario = 1;
  double time_s = 0.0;
  bool all = false;
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      auto value = [&]() -> std::string {
        if (i + 1 >= argc) throw lisn::Error(a + " needs a value (see --help)");
        return argv[++i];
      };
      auto number = [&](auto parse) {
        const std::string v = value();
        try {
          std::size_t used = 0;
          const auto x = parse(v, &used);
          if (used == v.size()) return x;
        } catch (const std::exception&) {
        }
        throw lisn::Error(a + " expects a number, got '" + v + "'");
      };
      if (a == "--help" || a == "-h") {
        std::fputs(kHelp, stdout);
        return 0;
      }
      if (a == "--task") task_name = value();
      else if (a == "--scenario") scenario = number([](const std::string& v, std::size_t* n) { return std::stoi(v, n); });
      else if (a == "--out") out = value();
      else if (a == "--time") time_s = number([](const std::string& v, std::size_t* n) { return std::stod(v, n); });
      else if (a == "--all") all = true;
      else throw lisn::Error("unknown argument '" + a + "' (see --help)");
    }
  } catch (const lisn::Error& e) {
    std::fprintf(stderr, "lisn_render: %s\n", e.what());
    return 2;
  }
  try {
    if (all) {
      for (const char* name : lisn::sim::kLisnTasks) render(lisn::sim::findTask(name), 0, time_s, out);
    } else {
      const auto task = lisn::sim::findTask(task_name);
      if (scenario < 1 || scenario > static_cast<int>(task.scenarios.size())) {
        std::fprintf(stderr, "lisn_render: task '%s' has scenarios 1..%zu\n", task.name.c_str(), task.scenarios.size());
        return 2;
      }
      render(task, static_cast<std::size_t>(scenario - 1), time_s, out);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lisn_render: %s\n", e.what());
    return 2;
  }
  return 0;
}

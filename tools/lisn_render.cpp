// SPDX-License-Identifier: Apache-2.0
// lisn_render: the first camera frame and the top-down view of a task's scenario, as PNG; or
// an episode as an MP4 (through ffmpeg), top-down or from the robot's camera.
//
//   lisn_render [--task NAME|FILE] [--scenario K] [--out DIR] [--time S]
//   lisn_render --all --out docs/images      (scenario 1 of each of the five tasks)
//   lisn_render --video ep.mp4 --task forklift_hurry --method modulator --scenario 1 [--repeat R] [--view camera]
#include <lisn/sim/bench.hpp>
#include <lisn/sim/camera.hpp>
#include <lisn/sim/episode.hpp>
#include <lisn/sim/results.hpp>
#include <lisn/sim/task_loader.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <optional>
#include <string>
#include <vector>

namespace {

const char* kHelp = R"(lisn_render — the first camera frame and the top-down view of a task's scenario, as PNG

usage:
  lisn_render [--task NAME|FILE] [--scenario K] [--time S] [--out DIR]
  lisn_render --all --out DIR
  lisn_render --video FILE.mp4 [--task T] [--method M] [--scenario K] [--repeat R] [--seed S]
              [--view topdown|camera] [--max-time S] [--trajectory FILE.jsonl]

  --task T       a task name or task file (default follow_doctor)
  --scenario K   its scenario K, 1-based (default 1)
  --time S       simulate S seconds first (default 0)
  --out DIR      where the PNGs go (default .)
  --all          scenario 1 of each of the five LISN tasks
  --help         this text

  --video FILE   an MP4 of the episode lisn_bench runs for --task, --method (default
                 modulator, the rules), --scenario, --repeat (default 0) and --seed (default
                 0): the episode is run again, which gives its trajectory to the byte, and drawn
                 at 10 frames a second, from above (--view topdown, the default: the robot's
                 path so far, its field of view, the people) or from the robot's camera
                 (--view camera). Needs ffmpeg on the PATH (tools/install-deps.sh installs it).
  --trajectory F the episode's trajectories/<episode>.jsonl: checked against the run, so a
                 video that would not show that episode is refused (a VLM run's is not the
                 rules' one)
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

// The episode of a lisn_bench job, stepped and drawn frame by frame into ffmpeg's stdin.
struct VideoRequest {
  std::string file, view = "topdown", method = "modulator";
  int repeat = 0;
  std::uint64_t seed = 0;
  std::optional<double> max_time;
  std::optional<std::string> trajectory;
};

bool onPath(const std::string& program) {
  const char* path = std::getenv("PATH");
  for (std::string rest = path ? path : ""; !rest.empty();) {
    const auto colon = rest.find(':');
    const std::string dir = rest.substr(0, colon);
    if (!dir.empty() && access((dir + "/" + program).c_str(), X_OK) == 0) return true;
    if (colon == std::string::npos) break;
    rest = rest.substr(colon + 1);
  }
  return false;
}

int video(const std::string& task_name, int scenario, const VideoRequest& v) {
  using namespace lisn::sim;
  if (v.view != "topdown" && v.view != "camera") throw lisn::Error("--view expects topdown or camera, got '" + v.view + "'");
  if (!onPath("ffmpeg"))
    throw lisn::Error("--video needs ffmpeg on the PATH to encode the MP4 (Debian: apt-get install ffmpeg; tools/install-deps.sh installs it)");
  std::vector<std::string> args{"--task", task_name, "--method", v.method, "--scenario", std::to_string(scenario), "--seed", std::to_string(v.seed)};
  if (v.max_time) args.insert(args.end(), {"--max-time", std::to_string(*v.max_time)});
  const BenchOptions options = parseBenchArgs(args);
  const BenchTasks tasks = loadBenchTasks(options);
  const Task& task = tasks.tasks.front();
  if (scenario < 1 || scenario > static_cast<int>(task.scenarios.size()))
    throw lisn::Error("--scenario " + std::to_string(scenario) + ": task '" + task.name + "' has scenarios 1.." + std::to_string(task.scenarios.size()));
  const Renderer own(task.scene);
  const BenchJob job{&task, v.method, static_cast<std::size_t>(scenario - 1), v.repeat, tasks.renderers.front() ? tasks.renderers.front().get() : &own};
  BenchEpisode setup = benchEpisode(job, options);
  Episode episode(task, job.scenario, v.repeat, v.seed, setup.modulator.get(), setup.config);
  const Renderer& renderer = *job.renderer;

  // One frame per record tick (10 Hz): the state each trajectory line holds.
  auto frame = [&]() {
    if (v.view == "camera") {
      CameraFrame f;
      renderer.renderCamera(episode.world(), CameraSpec{}, f);
      return std::move(f.image);
    }
    TopDownOptions o;
    o.camera_fov_rad = CameraSpec{}.fov_rad;
    std::vector<lisn::Vec2> path;
    for (const lisn::Pose2& p : episode.record().robot) path.push_back(p.position);
    path.push_back(episode.world().robot().pose.position);  // to where it is now
    o.path = path;
    return renderer.renderTopDown(episode.world(), o);
  };
  Image first = frame();
  const std::string size = std::to_string(first.width) + "x" + std::to_string(first.height);
  int fds[2];
  if (pipe(fds) != 0) throw std::runtime_error("cannot make a pipe to ffmpeg");
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(fds[0], 0);
    close(fds[1]);
    // H.264 in yuv420p needs an even width and height: padded by one pixel when odd.
    execlp("ffmpeg", "ffmpeg", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", size.c_str(), "-r", "10", "-i", "-",
           "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-c:v", "libx264", "-pix_fmt", "yuv420p", "-movflags", "+faststart", v.file.c_str(),
           static_cast<char*>(nullptr));
    _exit(127);
  }
  close(fds[0]);
  std::FILE* pipe_out = fdopen(fds[1], "wb");
  std::size_t frames = 0;
  bool broken = false;
  auto send = [&](const Image& img) {
    if (!broken && std::fwrite(img.rgb.data(), 1, img.rgb.size(), pipe_out) != img.rgb.size()) broken = true;
    ++frames;
  };
  // Frame k shows the world at k × 0.1 s, the time of the trajectory's sample k: before the
  // first step, then after each (the step that ends the episode records, and moves nothing).
  send(first);
  while (!broken && episode.step()) send(frame());
  std::fclose(pipe_out);
  int status = 0;
  waitpid(pid, &status, 0);
  if (broken || !WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw std::runtime_error("ffmpeg could not write " + v.file + " (exit " + std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) + ")");
  const EpisodeResult result = episode.finish();
  if (v.trajectory) {
    std::ifstream in(*v.trajectory, std::ios::binary);
    if (!in) throw lisn::Error("--trajectory " + *v.trajectory + ": cannot read it");
    std::ostringstream text;
    text << in.rdbuf();
    const std::string file = text.str();
    if (file != trajectoryJsonl(result.record))
      throw lisn::Error("--trajectory " + *v.trajectory + " is not this episode's (another method, seed, repeat or backend): " +
                        v.file + " shows the rules' run of it");
  }
  std::printf("%s: %zu frames (%s, %s view), %.1f s of %s %s scenario %d repeat %d: %s\n", v.file.c_str(), frames, size.c_str(),
              v.view.c_str(), result.sim_time_s, task.name.c_str(), v.method.c_str(), scenario, v.repeat, result.end_reason.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string task_name = "follow_doctor", out = ".";
  int scenario = 1;
  double time_s = 0.0;
  bool all = false;
  std::optional<VideoRequest> video_request;
  auto request = [&]() -> VideoRequest& {
    if (!video_request) video_request.emplace();
    return *video_request;
  };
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
      else if (a == "--video") request().file = value();
      else if (a == "--view") request().view = value();
      else if (a == "--method") request().method = value();
      else if (a == "--repeat") request().repeat = number([](const std::string& v, std::size_t* n) { return std::stoi(v, n); });
      else if (a == "--seed") request().seed = number([](const std::string& v, std::size_t* n) { return std::stoull(v, n); });
      else if (a == "--max-time") request().max_time = number([](const std::string& v, std::size_t* n) { return std::stod(v, n); });
      else if (a == "--trajectory") request().trajectory = value();
      else throw lisn::Error("unknown argument '" + a + "' (see --help)");
    }
    if (video_request && video_request->file.empty())
      throw lisn::Error("--view, --method, --repeat, --seed, --max-time and --trajectory go with --video FILE.mp4");
  } catch (const lisn::Error& e) {
    std::fprintf(stderr, "lisn_render: %s\n", e.what());
    return 2;
  }
  try {
    if (video_request) return video(task_name, scenario, *video_request);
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
  } catch (const lisn::Error& e) {
    std::fprintf(stderr, "lisn_render: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lisn_render: %s\n", e.what());
    return 3;
  }
  return 0;
}

// SPDX-License-Identifier: Apache-2.0
// lisn_render: the first camera frame and the top-down view of a task's scenario, as PNG; or
// an episode as an MP4 (through ffmpeg), top-down or from the robot's camera.
//
//   lisn_render [--task NAME|FILE] [--scenario K] [--out DIR] [--time S]
//   lisn_render --all --out docs/images      (scenario 1 of each of the five tasks)
//   lisn_render --video ep.mp4 --task forklift_hurry --method modulator --scenario 1 [--repeat R] [--view camera]
//   lisn_render --video ep.mp4 --trajectory out/trajectories/forklift_hurry_modulator_s1_r0.jsonl
#include <lisn/nav/methods.hpp>
#include <lisn/sim/bench.hpp>
#include <lisn/sim/camera.hpp>
#include <lisn/sim/episode.hpp>
#include <lisn/sim/results.hpp>
#include <lisn/sim/task_loader.hpp>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <optional>
#include <span>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace {

const char* kHelp = R"(lisn_render — the first camera frame and the top-down view of a task's scenario, as PNG

usage:
  lisn_render [--task NAME|FILE] [--scenario K] [--time S] [--out DIR]
  lisn_render --all --out DIR
  lisn_render --video FILE.mp4 [--task T] [--method M] [--scenario K] [--repeat R] [--seed S]
              [--view topdown|camera] [--max-time S]
  lisn_render --video FILE.mp4 --trajectory FILE.jsonl [--task T] [--scenario K] [--view V]

  --task T       a task name or task file (default follow_doctor)
  --scenario K   its scenario K, 1-based (default 1)
  --time S       simulate S seconds first (default 0)
  --out DIR      where the PNGs go (default .)
  --all          scenario 1 of each of the five LISN tasks
  --help         this text

  --video FILE   an MP4 of an episode at 10 frames a second, from above (--view topdown,
                 the default: the robot's path so far, its field of view, the people) or from
                 the robot's camera (--view camera). Needs ffmpeg on the PATH
                 (tools/install-deps.sh installs it). Without --trajectory, the episode
                 lisn_bench runs for --task, --method (default modulator, the rules),
                 --scenario, --repeat (default 0) and --seed (default 0), run again: its
                 trajectory to the byte.
  --trajectory F the episode of a trajectory file, trajectories/<episode>.jsonl of any run
                 (a VLM's too), drawn as the file has it; its task and scenario from its name,
                 unless --task and --scenario are given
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

// An episode drawn frame by frame into ffmpeg's stdin: run again on the rules, or read from
// its trajectory file.
struct VideoRequest {
  std::string file, view = "topdown";
  std::optional<std::string> method;
  std::optional<int> repeat;
  std::optional<std::uint64_t> seed;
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

// ffmpeg reading raw RGB frames of one size on its stdin, writing an H.264 MP4 at 10 frames a
// second (the record rate: a frame per trajectory sample). It writes FILE.part and renames it
// to FILE once ffmpeg has finished well: a failure on the way leaves FILE as it was (a video
// of an earlier run, or nothing) and no half-written one.
class Mp4Writer {
 public:
  Mp4Writer(std::string file, int width, int height) : file_(std::move(file)), part_(file_ + ".part") {
    const std::string size = std::to_string(width) + "x" + std::to_string(height);
    int fds[2];
    if (pipe(fds) != 0) throw std::runtime_error(std::string("cannot make a pipe to ffmpeg: ") + std::strerror(errno));
    pid_ = fork();
    if (pid_ < 0) {
      const int err = errno;
      close(fds[0]);
      close(fds[1]);
      throw std::runtime_error(std::string("cannot start ffmpeg: ") + std::strerror(err));
    }
    if (pid_ == 0) {
      signal(SIGPIPE, SIG_DFL);  // ignored in lisn_render; an exec'd program keeps an ignored signal ignored
      dup2(fds[0], 0);
      close(fds[0]);
      close(fds[1]);
      // H.264 in yuv420p needs an even width and height: padded by one pixel when odd.
      execlp("ffmpeg", "ffmpeg", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", size.c_str(), "-r", "10", "-i",
             "-", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-c:v", "libx264", "-pix_fmt", "yuv420p", "-movflags", "+faststart", "-f", "mp4",
             part_.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    close(fds[0]);
    out_ = fdopen(fds[1], "wb");
    if (!out_) {
      const int err = errno;
      close(fds[1]);
      reap();
      throw std::runtime_error(std::string("cannot write to ffmpeg: ") + std::strerror(err));
    }
  }
  Mp4Writer(const Mp4Writer&) = delete;
  Mp4Writer& operator=(const Mp4Writer&) = delete;
  ~Mp4Writer() {  // abandoned (an error on the way)
    if (!out_) return;
    std::fclose(out_);
    kill(pid_, SIGTERM);
    reap();
  }

  /// False once ffmpeg stopped reading (it failed: finish() says so). SIGPIPE is ignored (main),
  /// so a write to an ffmpeg that died fails here instead of killing lisn_render.
  bool send(const lisn::sim::Image& img) {
    if (!broken_ && std::fwrite(img.rgb.data(), 1, img.rgb.size(), out_) != img.rgb.size()) broken_ = true;
    if (!broken_) ++frames_;
    return !broken_;
  }
  void finish() {
    if (std::fclose(out_) != 0) broken_ = true;
    out_ = nullptr;
    const int status = reap();
    std::error_code ec;
    if (!broken_ && status == 0) {
      std::filesystem::rename(part_, file_, ec);
      if (!ec) return;
    }
    std::filesystem::remove(part_, ec);
    throw std::runtime_error("ffmpeg could not write " + file_ + (status > 0 ? " (exit " + std::to_string(status) + ")" : "") +
                             (broken_ ? " (it stopped reading frames)" : ""));
  }
  [[nodiscard]] std::size_t frames() const { return frames_; }

 private:
  int reap() {  // waits for ffmpeg; its exit code, or −1; removes what it left when that is not 0
    int status = 0;
    const int code = waitpid(pid_, &status, 0) == pid_ && WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    std::error_code ec;
    if (code != 0) std::filesystem::remove(part_, ec);
    return code;
  }
  std::string file_, part_;
  pid_t pid_ = -1;
  std::FILE* out_ = nullptr;
  bool broken_ = false;
  std::size_t frames_ = 0;
};

// One frame of `world`: the robot's camera, or the top-down view with the path so far.
lisn::sim::Image videoFrame(const lisn::sim::Renderer& renderer, const lisn::sim::World& world, const std::string& view,
                            std::span<const lisn::Vec2> path) {
  using namespace lisn::sim;
  if (view == "camera") {
    CameraFrame f;
    renderer.renderCamera(world, CameraSpec{}, f);
    return std::move(f.image);
  }
  TopDownOptions o;
  o.camera_fov_rad = CameraSpec{}.fov_rad;
  o.path = path;
  return renderer.renderTopDown(world, o);
}

void checkVideoRequest(const VideoRequest& v) {
  if (v.view != "topdown" && v.view != "camera") throw lisn::Error("--view expects topdown or camera, got '" + v.view + "'");
  if (!onPath("ffmpeg"))
    throw lisn::Error("--video needs ffmpeg on the PATH to encode the MP4 (Debian: apt-get install ffmpeg; tools/install-deps.sh installs it)");
}

// The episode lisn_bench runs for the job, run again: its trajectory to the byte.
int videoOfRun(const std::string& task_name, int scenario, const VideoRequest& v) {
  using namespace lisn::sim;
  checkVideoRequest(v);
  const std::string method = v.method.value_or("modulator");
  const int repeat = v.repeat.value_or(0);
  const std::uint64_t seed = v.seed.value_or(0);
  std::vector<std::string> args{"--task", task_name, "--method", method, "--scenario", std::to_string(scenario), "--seed", std::to_string(seed)};
  if (v.max_time) args.insert(args.end(), {"--max-time", std::to_string(*v.max_time)});
  const BenchOptions options = parseBenchArgs(args);
  const BenchTasks tasks = loadBenchTasks(options);
  const Task& task = tasks.tasks.front();
  if (scenario < 1 || scenario > static_cast<int>(task.scenarios.size()))
    throw lisn::Error("--scenario " + std::to_string(scenario) + ": task '" + task.name + "' has scenarios 1.." + std::to_string(task.scenarios.size()));
  const Renderer own(task.scene);
  const BenchJob job{&task, method, static_cast<std::size_t>(scenario - 1), repeat, tasks.renderers.front() ? tasks.renderers.front().get() : &own};
  BenchEpisode setup = benchEpisode(job, options);
  Episode episode(task, job.scenario, repeat, seed, setup.modulator.get(), setup.config);
  // Frame k shows the world at k × 0.1 s, the time of the trajectory's sample k: before the
  // first step, then after each (the step that ends the episode records, and moves nothing).
  std::vector<lisn::Vec2> path;
  std::size_t recorded = 0;
  auto frame = [&]() {
    path.resize(recorded);  // the recorded samples drawn so far, then those since, then where it is now
    for (const auto& robot = episode.record().robot; recorded < robot.size(); ++recorded) path.push_back(robot[recorded].position);
    path.push_back(episode.world().robot().pose.position);
    return videoFrame(*job.renderer, episode.world(), v.view, path);
  };
  const Image first = frame();
  Mp4Writer mp4(v.file, first.width, first.height);
  for (bool more = mp4.send(first); more && episode.step();) more = mp4.send(frame());
  mp4.finish();
  const EpisodeResult result = episode.finish();
  std::printf("%s: %zu frames (%dx%d, %s view), %.1f s of %s %s scenario %d repeat %d, run again on the rules: %s\n", v.file.c_str(),
              mp4.frames(), first.width, first.height, v.view.c_str(), result.sim_time_s, task.name.c_str(), method.c_str(), scenario,
              repeat, result.end_reason.c_str());
  return 0;
}

// lisn_bench names a trajectory <task>_<method>_s<K>_r<R>.jsonl; the task and the scenario of
// one so named, when the command line does not give them.
std::pair<std::string, int> episodeOfTrajectoryName(const std::filesystem::path& file) {
  const std::string stem = file.stem().string();
  const auto r = stem.rfind("_r"), s = stem.rfind("_s", r);
  const auto digits = [](const std::string& t) {
    return !t.empty() && t.size() < 9 && std::all_of(t.begin(), t.end(), [](unsigned char c) { return std::isdigit(c) != 0; });
  };
  if (r != std::string::npos && s != std::string::npos && digits(stem.substr(r + 2)) && digits(stem.substr(s + 2, r - s - 2))) {
    const std::string task_method = stem.substr(0, s);
    std::string best;  // the longest method name that ends it: vlm_social_nav, not a shorter one
    for (const std::string& m : lisn::MethodRegistry::global().names())
      if (task_method.size() > m.size() + 1 && task_method.ends_with("_" + m) && m.size() > best.size()) best = m;
    if (!best.empty()) return {task_method.substr(0, task_method.size() - best.size() - 1), std::stoi(stem.substr(s + 2, r - s - 2))};
  }
  throw lisn::Error("--trajectory " + file.string() + ": the name is not lisn_bench's <task>_<method>_s<K>_r<R>.jsonl: give --task and --scenario");
}

// The episode as its trajectory file has it: any method, any backend (a VLM run too).
int videoOfTrajectory(std::optional<std::string> task_name, std::optional<int> scenario, const VideoRequest& v) {
  using namespace lisn::sim;
  if (v.method || v.repeat || v.seed || v.max_time)
    throw lisn::Error("--trajectory draws the episode in the file: --method, --repeat, --seed and --max-time choose a run to run again, "
                      "and do not go with it");
  checkVideoRequest(v);
  const std::filesystem::path file = *v.trajectory;
  const lisn::EpisodeRecord record = readTrajectoryJsonl(file);
  if (!task_name || !scenario) {
    const auto [named_task, named_scenario] = episodeOfTrajectoryName(file);
    if (!task_name) task_name = named_task;
    if (!scenario) scenario = named_scenario;
  }
  const Task task = findTask(*task_name);
  if (*scenario < 1 || *scenario > static_cast<int>(task.scenarios.size()))
    throw lisn::Error("--scenario " + std::to_string(*scenario) + ": task '" + task.name + "' has scenarios 1.." + std::to_string(task.scenarios.size()));
  const Scenario& sc = task.scenarios[static_cast<std::size_t>(*scenario - 1)];
  World world(task.scene, record.robot.front(), sc.pedestrians, WorldConfig{}, 0);
  const Renderer renderer(task.scene);
  const auto place = [&](std::size_t k) {
    try {
      world.placeAt(record, k);
    } catch (const lisn::Error& e) {
      throw lisn::Error("--trajectory " + file.string() + " is not an episode of " + task.name + " scenario " + std::to_string(*scenario) +
                        ": " + e.what());
    }
  };
  if (record.objects.empty() && !task.scene.dynamic_objects.empty())
    std::fprintf(stderr, "lisn_render: note: %s has no poses of the moving objects (a file written before they were recorded): they are "
                 "drawn where they start\n", file.string().c_str());
  std::vector<lisn::Vec2> path;
  place(0);
  path.push_back(record.robot[0].position);
  const Image first = videoFrame(renderer, world, v.view, path);
  Mp4Writer mp4(v.file, first.width, first.height);
  bool more = mp4.send(first);
  for (std::size_t k = 1; more && k < record.t.size(); ++k) {
    place(k);
    path.push_back(record.robot[k].position);
    more = mp4.send(videoFrame(renderer, world, v.view, path));
  }
  mp4.finish();
  std::printf("%s: %zu frames (%dx%d, %s view), %.1f s of %s scenario %d, drawn from %s\n", v.file.c_str(), mp4.frames(), first.width,
              first.height, v.view.c_str(), record.t.back(), task.name.c_str(), *scenario, file.string().c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  signal(SIGPIPE, SIG_IGN);  // ffmpeg dying mid-video is an error to report (Mp4Writer), not a kill
  std::optional<std::string> task_given;
  std::optional<int> scenario_given;
  std::string out = ".";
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
      if (a == "--task") task_given = value();
      else if (a == "--scenario") scenario_given = number([](const std::string& v, std::size_t* n) { return std::stoi(v, n); });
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
    const std::string task_name = task_given.value_or("follow_doctor");
    const int scenario = scenario_given.value_or(1);
    if (video_request && video_request->trajectory) return videoOfTrajectory(task_given, scenario_given, *video_request);
    if (video_request) return videoOfRun(task_name, scenario, *video_request);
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

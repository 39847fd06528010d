// SPDX-License-Identifier: Apache-2.0
// lisn.Env: one task's scenario as a Gymnasium-style environment over lisn::sim::Episode. The
// episode is configured as lisn_bench configures it (benchEpisode), so the same task, method,
// scenario, repeat and seed give lisn_bench's trajectory to the byte.
#include "env.hpp"

#include "arrays.hpp"
#include "json_bridge.hpp"
#include "modulator.hpp"

#include <lisn/nav/methods.hpp>
#include <lisn/sim/results.hpp>
#include <lisn/sim/task_loader.hpp>
#include <pybind11/stl.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>

namespace lisn::python {
namespace {

constexpr const char* kObservables[] = {"scan", "camera", "depth", "people", "topdown"};

}  // namespace

PyEnv::PyEnv(const std::string& task, int scenario, const std::string& method, const std::vector<std::string>& observe,
             py::object modulator, const std::vector<std::string>& args, py::object reward, std::optional<double> max_time)
    : modulator_(std::move(modulator)), reward_(std::move(reward)) {
  for (const std::string& o : observe) {
    if (std::find(std::begin(kObservables), std::end(kObservables), o) == std::end(kObservables))
      throw py::value_error("observe: unknown observation '" + o + "': expected any of scan, camera, depth, people, topdown");
    if (o == "scan") observe_scan_ = true;
    if (o == "camera") observe_camera_ = true;
    if (o == "depth") observe_depth_ = true;
    if (o == "people") observe_people_ = true;
    if (o == "topdown") observe_topdown_ = true;
  }
  if (!reward_.is_none() && !PyCallable_Check(reward_.ptr())) throw py::type_error("reward: expected a callable reward(env, obs, info)");
  std::vector<std::string> argv{"--task", task, "--method", method};
  argv.insert(argv.end(), args.begin(), args.end());
  options_ = sim::parseBenchArgs(argv);
  if (options_.tasks.size() != 1 || options_.methods.size() != 1)
    throw py::value_error("lisn.Env runs one task and one method (got task '" + task + "', method '" + method + "')");
  if (max_time) options_.max_time = *max_time;
  if (!modulator_.is_none()) {
    if (!MethodRegistry::global().at(method).hasSlowLoop())
      throw py::value_error("method '" + method + "' has no slow loop: a modulator would never be asked (try method='modulator')");
    if (!py::isinstance<py::type>(modulator_) && !py::hasattr(modulator_, "decide"))
      throw py::type_error("modulator: expected a lisn.Modulator (an instance, or a class: one instance per episode)");
    options_.backend = "python";
    // Called at each reset, with the GIL: a class gives each episode a fresh instance.
    options_.make_modulator = [this](const sim::BenchJob&) -> std::unique_ptr<Modulator> {
      decider_ = py::isinstance<py::type>(modulator_) ? modulator_() : modulator_;
      return std::make_unique<PyModulator>(decider_);
    };
  }
  tasks_ = sim::loadBenchTasks(options_);
  const sim::Task& t = tasks_.tasks.front();
  if (scenario < 1 || scenario > static_cast<int>(t.scenarios.size()))
    throw py::value_error("scenario " + std::to_string(scenario) + ": task '" + t.name + "' has scenarios 1.." +
                          std::to_string(t.scenarios.size()));
  scenario_ = scenario;
  renderer_ = tasks_.renderers.front().get();
  instruction_ = py::str(t.instruction);
}

PyEnv::~PyEnv() {
  try {
    endEpisode();
  } catch (...) {  // nothing to report to
  }
}

const sim::Renderer& PyEnv::renderer() {
  if (!renderer_) {
    own_renderer_ = std::make_unique<sim::Renderer>(tasks_.tasks.front().scene);
    renderer_ = own_renderer_.get();
  }
  return *renderer_;
}

sim::Episode& PyEnv::episode() {
  if (busy_) throw Error("lisn.Env: the env is stepping (called from decide() or another thread while step() runs)");
  if (!episode_) throw Error("lisn.Env: call reset() first");
  return *episode_;
}

py::tuple PyEnv::reset(std::optional<std::uint64_t> seed, std::optional<py::dict> options) {
  if (busy_) throw Error("lisn.Env.reset: the env is stepping (called from decide(), a reward, or another thread)");
  // Parsed and checked before anything changes: a bad reset leaves the env as it was.
  std::uint64_t next_seed = seed_;
  int next_repeat = repeat_, next_scenario = scenario_;
  if (seed) {
    next_seed = *seed;
    next_repeat = 0;
  } else if (episode_) {
    ++next_repeat;  // Gymnasium: a reset without a seed is the next episode of the same stream
  }
  if (options) {
    for (const auto& [key, value] : *options) {
      const std::string k = py::str(key);
      if (k != "repeat" && k != "scenario") throw py::value_error("reset options: unknown key '" + k + "': expected 'repeat' or 'scenario'");
      if (!py::isinstance<py::int_>(value) || py::isinstance<py::bool_>(value))
        throw py::type_error("reset options: '" + k + "' must be an int, got " + std::string(py::str(py::repr(value))));
      const auto v = value.cast<long long>();  // a Python int: any size; ours: an int
      if (v < 0 || v > 1'000'000'000)
        throw py::value_error("reset options: '" + k + "' = " + std::to_string(v) + ": expected 0 or more (and at most 10^9)");
      (k == "repeat" ? next_repeat : next_scenario) = static_cast<int>(v);
    }
  }
  const sim::Task& t = tasks_.tasks.front();
  if (next_scenario < 1 || next_scenario > static_cast<int>(t.scenarios.size()))
    throw py::value_error("scenario " + std::to_string(next_scenario) + ": task '" + t.name + "' has scenarios 1.." +
                          std::to_string(t.scenarios.size()));
  if (next_repeat < 0) throw py::value_error("repeat " + std::to_string(next_repeat) + ": expected 0 or more");
  const sim::BenchJob job{&t, options_.methods.front(), static_cast<std::size_t>(next_scenario - 1), next_repeat, renderer_};
  endEpisode();
  seed_ = next_seed;
  repeat_ = next_repeat;
  scenario_ = next_scenario;
  sim::BenchEpisode setup = sim::benchEpisode(job, options_);
  bench_modulator_ = std::move(setup.modulator);
  if (!setup.config.renderer && (observe_camera_ || observe_depth_ || observe_topdown_)) setup.config.renderer = &renderer();
  if (py::hasattr(reward_, "reset")) reward_.attr("reset")();
  episode_ = std::make_unique<sim::Episode>(t, job.scenario, repeat_, seed_, bench_modulator_.get(), setup.config);
  py::dict info = stepInfo();
  return py::make_tuple(observation(), info);
}

void PyEnv::endEpisode() {
  // Without the GIL: on the realtime clock the episode waits for a reply in flight as it goes,
  // which a server in this process must be free to send. PyModulator takes the GIL itself.
  py::gil_scoped_release release;
  episode_.reset();  // the episode goes before its modulator
  bench_modulator_.reset();
  result_.reset();
}

py::tuple PyEnv::step(const py::object& action) {
  sim::Episode& e = episode();
  if (e.ended()) throw Error("lisn.Env.step: the episode has ended; call reset()");
  std::optional<sim::Episode::Command> command;
  if (!action.is_none()) {
    const auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(action);
    if (!a || a.size() != 2)
      throw py::value_error("lisn.Env.step: the action is (v, omega), two numbers, or None for the navigator's command");
    const double* v = a.data();
    if (!std::isfinite(v[0]) || !std::isfinite(v[1]))
      throw py::value_error("lisn.Env.step: the action (" + std::to_string(v[0]) + ", " + std::to_string(v[1]) + ") is not finite");
    command = sim::Episode::Command{v[0], v[1]};
  }
  {
    // busy_ while the GIL is out: decide(), or another thread, must not reset or step this env
    // under the episode's feet.
    busy_ = true;
    struct Done {
      bool& busy;
      ~Done() { busy = false; }
    } done{busy_};
    py::gil_scoped_release release;  // a Python modulator takes it back for its decide()
    const auto t0 = std::chrono::steady_clock::now();
    e.step(command);
    native_step_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  py::dict info = stepInfo();
  const bool ended = e.ended();
  bool truncated = false;
  if (ended) {
    result_ = e.finish();
    info["end_reason"] = result_->end_reason;
    info["success"] = result_->metrics.success;
    info["metrics"] = fromJson(sim::metricsJson(result_->metrics));
    truncated = result_->end_reason == "timeout";
  }
  py::object obs = observation();
  double reward = 0.0;  // last: the reward function may do anything with the env, reset it too
  if (!reward_.is_none()) reward = reward_(py::cast(this, py::return_value_policy::reference), obs, info).cast<double>();
  return py::make_tuple(obs, reward, ended && !truncated, truncated, info);
}

int PyEnv::stepNative(int n) {
  sim::Episode& e = episode();
  int steps = 0;
  busy_ = true;
  struct Done {
    bool& busy;
    ~Done() { busy = false; }
  } done{busy_};
  py::gil_scoped_release release;
  while (steps < n && e.step()) ++steps;
  return steps;
}

py::dict PyEnv::stepInfo() {
  const sim::Episode& e = episode();
  py::dict info;
  info["time"] = e.time();
  info["collisions"] = e.world().collisions().size();
  const NavCommand& c = e.lastCommand();
  info["command"] = py::make_tuple(c.linear, c.angular);
  return info;
}

py::dict PyEnv::observation() {
  const sim::Episode& e = episode();
  const sim::World& w = e.world();
  py::dict obs;
  const RobotState r = w.robot();
  obs["robot"] = ownedArray<double>({r.pose.position.x(), r.pose.position.y(), r.pose.yaw, r.linear_velocity, r.angular_velocity}, {5});
  obs["time"] = e.time();
  obs["instruction"] = instruction_;
  if (observe_scan_) obs["scan"] = ownedArray<float>(std::vector<float>(e.scan().ranges), {static_cast<py::ssize_t>(e.scan().ranges.size())});
  if (observe_people_) obs["people"] = people();
  if (observe_camera_ || observe_depth_) {
    sim::CameraFrame frame;
    renderer().renderCamera(w, e.config().camera, frame, observe_camera_ ? sim::Renderer::Fill::kAll : sim::Renderer::Fill::kDepthAndInstance);
    const auto h = static_cast<py::ssize_t>(frame.spec.height), wd = static_cast<py::ssize_t>(frame.spec.width);
    if (observe_camera_) obs["camera"] = ownedArray<std::uint8_t>(std::move(frame.image.rgb), {h, wd, 3});
    if (observe_depth_) obs["depth"] = ownedArray<float>(std::move(frame.depth), {h, wd});
  }
  if (observe_topdown_) obs["topdown"] = topdown();
  return obs;
}

py::array_t<double> PyEnv::people() {
  const sim::Episode& e = episode();
  const auto peds = e.world().pedestrians();
  const auto tracked = e.trackedPeople();
  std::vector<double> rows;
  rows.reserve(peds.size() * 7);
  for (const sim::PedestrianState& p : peds) {
    const bool seen = std::any_of(tracked.begin(), tracked.end(), [&](const TrackedPerson& t) { return t.id == p.id; });
    rows.insert(rows.end(), {static_cast<double>(p.id), p.position.x(), p.position.y(), p.velocity.x(), p.velocity.y(),
                             p.spec->radius, seen ? 1.0 : 0.0});
  }
  return ownedArray<double>(std::move(rows), {static_cast<py::ssize_t>(peds.size()), 7});
}

py::array_t<std::uint8_t> PyEnv::topdown() {
  sim::Image img = renderer().renderTopDown(episode().world());
  const auto h = static_cast<py::ssize_t>(img.height), w = static_cast<py::ssize_t>(img.width);
  return ownedArray<std::uint8_t>(std::move(img.rgb), {h, w, 3});
}

py::dict PyEnv::callTool(const std::string& name, const py::kwargs& args) {
  sim::Episode& e = episode();
  if (e.ended()) throw Error("lisn.Env.call_tool: the episode has ended; call reset()");
  return outcomeDict(e.callTool({"", name, toJson(args)}));
}

py::object PyEnv::target() {
  const sim::Episode& e = episode();
  const sim::Task& t = e.task();
  if (t.success.goal) {
    const SuccessSpec::Goal& g = *t.success.goal;
    if (g.point) return py::make_tuple(g.point->x(), g.point->y());
    if (g.object_footprint.size() >= 3) {
      const Vec2 c = vertexMean(g.object_footprint);
      return py::make_tuple(c.x(), c.y());
    }
    for (const NamedRegion& r : t.scene.regions)
      if (isGoalRegion(t.success, r)) {
        const Vec2 c = vertexMean(r.polygon);
        return py::make_tuple(c.x(), c.y());
      }
  }
  for (const sim::PedestrianState& p : e.world().pedestrians())
    if (isFollowSubject(t.success, p.spec->name, p.spec->type)) return py::make_tuple(p.position.x(), p.position.y());
  const sim::Scenario& s = t.scenarios[static_cast<std::size_t>(scenario_ - 1)];
  if (s.goal) return py::make_tuple(s.goal->position.x(), s.goal->position.y());
  return py::none();
}

std::string PyEnv::trajectoryJsonl() {
  return sim::trajectoryJsonl(result_ ? result_->record : episode().record());
}

std::string PyEnv::slowLoopJsonl() {
  if (!result_) throw Error("lisn.Env.slow_loop_jsonl: the episode has not ended");
  return sim::slowLoopJsonl(result_->modulations);
}

void bindEnv(py::module_& m) {
  py::class_<PyEnv>(m, "_Env")
      .def(py::init<const std::string&, int, const std::string&, const std::vector<std::string>&, py::object,
                    const std::vector<std::string>&, py::object, std::optional<double>>(),
           py::arg("task"), py::arg("scenario") = 1, py::arg("method") = "modulator",
           py::arg("observe") = std::vector<std::string>{"scan", "people"}, py::arg("modulator") = py::none(),
           py::arg("args") = std::vector<std::string>{}, py::arg("reward") = py::none(), py::arg("max_time") = py::none())
      .def("reset", &PyEnv::reset, py::arg("seed") = py::none(), py::arg("options") = py::none())
      .def("step", &PyEnv::step, py::arg("action") = py::none())
      .def("_step_native", &PyEnv::stepNative, py::arg("n"))
      .def_property_readonly("_native_step_seconds", [](const PyEnv& e) { return e.nativeStepSeconds(); },
                             "wall seconds spent inside the C++ step by step() since the env was made (lisn.perf)")
      .def("call_tool", &PyEnv::callTool, py::arg("name"))
      .def("people", &PyEnv::people)
      .def("render", &PyEnv::topdown)
      .def("target", &PyEnv::target)
      .def("trajectory_jsonl", &PyEnv::trajectoryJsonl)
      .def("slow_loop_jsonl", &PyEnv::slowLoopJsonl)
      .def_property_readonly("time", [](PyEnv& e) { return e.episode().time(); })
      .def_property_readonly("modulator", &PyEnv::decider, "the episode's Python modulator (None without one)")
      .def_property_readonly("ended", [](PyEnv& e) { return e.episode().ended(); })
      .def_property_readonly("task_name", [](const PyEnv& e) { return e.taskName(); })
      .def_property_readonly("instruction", [](const PyEnv& e) { return e.instruction(); })
      .def_property_readonly("scenario", &PyEnv::scenario)
      .def_property_readonly("repeat", &PyEnv::repeat)
      .def_property_readonly("seed", &PyEnv::seed)
      .def_property_readonly("scenarios", [](const PyEnv& e) { return e.scenarios(); })
      .def_property_readonly("max_speed", [](const PyEnv&) {
        const sim::RobotSpec r = sim::WorldConfig{}.robot;  // lisn_bench's robot
        return py::make_tuple(r.max_linear, r.max_angular);
      });
}

}  // namespace lisn::python

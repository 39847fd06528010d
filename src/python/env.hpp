// SPDX-License-Identifier: Apache-2.0
#pragma once
// lisn.Env's C++ side (the Python wrapper in lisn/__init__.py documents its API).
#include <lisn/sim/bench.hpp>
#include <lisn/sim/camera.hpp>
#include <lisn/sim/episode.hpp>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace lisn::python {

namespace py = pybind11;

class PyEnv {
 public:
  PyEnv(const std::string& task, int scenario, const std::string& method, const std::vector<std::string>& observe,
        py::object modulator, const std::vector<std::string>& args, py::object reward, std::optional<double> max_time);
  ~PyEnv();
  PyEnv(const PyEnv&) = delete;
  PyEnv& operator=(const PyEnv&) = delete;

  py::tuple reset(std::optional<std::uint64_t> seed, std::optional<py::dict> options);
  py::tuple step(const py::object& action);
  int stepNative(int n);  ///< n steps with no Python in between (lisn_perf's baseline)
  py::dict callTool(const std::string& name, const py::kwargs& args);
  py::array_t<double> people();
  py::array_t<std::uint8_t> topdown();
  py::object target();
  std::string trajectoryJsonl();
  std::string slowLoopJsonl();
  sim::Episode& episode();

  [[nodiscard]] std::string taskName() const { return tasks_.tasks.front().name; }
  [[nodiscard]] std::string instruction() const { return tasks_.tasks.front().instruction; }
  [[nodiscard]] int scenario() const { return scenario_; }
  [[nodiscard]] int repeat() const { return repeat_; }
  [[nodiscard]] std::uint64_t seed() const { return seed_; }
  [[nodiscard]] double nativeStepSeconds() const { return native_step_s_; }
  [[nodiscard]] py::object decider() const { return decider_ ? decider_ : py::none(); }
  [[nodiscard]] int scenarios() const { return static_cast<int>(tasks_.tasks.front().scenarios.size()); }

 private:
  const sim::Renderer& renderer();
  void endEpisode();
  py::dict observation();
  py::dict stepInfo();

  py::object modulator_;  // a Python modulator (an instance, or a class), or None
  py::object decider_;    // the episode's modulator instance
  py::object reward_;     // reward(env, obs, info), or None
  sim::BenchOptions options_;
  sim::BenchTasks tasks_;
  const sim::Renderer* renderer_ = nullptr;
  std::unique_ptr<sim::Renderer> own_renderer_;
  py::str instruction_;
  bool observe_scan_ = false, observe_camera_ = false, observe_depth_ = false, observe_people_ = false, observe_topdown_ = false;
  int scenario_ = 1;
  int repeat_ = 0;
  std::uint64_t seed_ = 0;
  double native_step_s_ = 0.0;  // inside Episode::step, over every step() call
  bool busy_ = false;           // step() runs (the GIL released): no reset, step or look meanwhile
  std::unique_ptr<Modulator> bench_modulator_;
  std::unique_ptr<sim::Episode> episode_;
  std::optional<sim::EpisodeResult> result_;
};

void bindEnv(py::module_& m);

}  // namespace lisn::python

// SPDX-License-Identifier: Apache-2.0
// The `lisn._lisn` extension: errors as Python exceptions, the environment, Python modulators
// and the benchmark runner. The pure-Python package around it is lisn/__init__.py.
#include "bench.hpp"
#include "env.hpp"
#include "modulator.hpp"

#include <lisn/core/controller_params.hpp>
#include <lisn/modulation/data_dir.hpp>
#include <lisn/modulation/vlm.hpp>
#include <lisn/sim/bench.hpp>
#include <lisn/sim/episode.hpp>
#include <lisn/sim/task_loader.hpp>
#include <pybind11/stl.h>

PYBIND11_MODULE(_lisn, m) {
  namespace py = pybind11;
  m.doc() = "LISN: language-instructed social navigation (the C++ library's Python API)";
  // Translators are tried newest first: the base class goes first.
  auto& error = py::register_exception<lisn::Error>(m, "Error", PyExc_ValueError);
  py::register_exception<lisn::sim::TaskError>(m, "TaskError", error.ptr());
  py::register_exception<lisn::sim::UsageError>(m, "UsageError", error.ptr());
  py::register_exception<lisn::ParamError>(m, "ParamError", error.ptr());
  py::register_exception<lisn::sim::EpisodeCancelled>(m, "EpisodeCancelled", error.ptr());
  lisn::python::bindModulators(m);
  lisn::python::bindEnv(m);
  lisn::python::bindBench(m);
  m.def(
      "system_prompt",
      [](const std::string& method) {
        lisn::VlmConfig config;
        if (method == "modulator") config.method = lisn::VlmConfig::Method::kModulator;
        else if (method == "vlm_nav") config.method = lisn::VlmConfig::Method::kVlmNav;
        else if (method == "vlm_social_nav") config.method = lisn::VlmConfig::Method::kVlmSocialNav;
        else throw lisn::Error("system_prompt: unknown method '" + method + "': expected modulator, vlm_nav or vlm_social_nav");
        return lisn::vlmSystemPrompt(config);
      },
      py::arg("method") = "modulator", "the system prompt lisn's own VLM client sends for a method");
  m.def(
      "tasks_dir", [] { return lisn::tasksDir().string(); },
      "where the task files are found ($LISN_TASKS_DIR, the install prefix, the source tree)");
  m.def("tasks", [] {
    std::vector<std::string> names(std::begin(lisn::sim::kLisnTasks), std::end(lisn::sim::kLisnTasks));
    return names;
  }, "the paper's five tasks, by name");
  m.def("extra_tasks", &lisn::sim::extraTaskNames, "LISN's own tasks beyond the paper's (docs/tasks.md), by name");
}

// SPDX-License-Identifier: Apache-2.0
// lisn.run_bench's C++ side: lisn_bench's own runner (runBench, writeBenchOutputs) with a
// Python modulator for every method's slow loop. The GIL is released while the episodes run;
// each Python decide() takes it back, so --jobs N never waits on a lock it holds itself.
#include "bench.hpp"

#include "modulator.hpp"

#include <lisn/nav/methods.hpp>
#include <lisn/sim/bench.hpp>
#include <lisn/sim/results.hpp>
#include <pybind11/stl.h>

#include <exception>
#include <filesystem>
#include <mutex>

namespace lisn::python {
namespace {

// The first exception a Python modulator raised, re-raised as itself once the run is over
// (runBench reports a failed episode as text).
struct FirstError {
  std::mutex mutex;
  std::exception_ptr error;
};

class RecordingPyModulator final : public Modulator {
 public:
  RecordingPyModulator(py::object decider, FirstError& first) : inner_(std::move(decider)), first_(first) {}
  [[nodiscard]] std::string name() const override { return inner_.name(); }
  void request(const Observation& obs) override {
    try {
      inner_.request(obs);
    } catch (...) {
      std::lock_guard<std::mutex> lock(first_.mutex);
      if (!first_.error) first_.error = std::current_exception();
      throw;
    }
  }
  std::optional<ModulationReply> poll() override { return inner_.poll(); }
  std::optional<ModulationReply> wait() override { return inner_.wait(); }

 private:
  PyModulator inner_;
  FirstError& first_;
};

}  // namespace

bool runBenchPython(const std::vector<std::string>& args, const std::vector<std::string>& methods, const py::object& factory,
                    bool quiet) {
  sim::BenchOptions o = sim::parseBenchArgs(args);
  for (const std::string& m : methods)
    if (!MethodRegistry::global().find(m))
      throw sim::UsageError("unknown method '" + m + "' (methods: " + [] {
        std::string all;
        for (const std::string& n : MethodRegistry::global().names()) all += (all.empty() ? "" : ", ") + n;
        return all;
      }() + ")");
  if (!methods.empty()) o.methods = methods;
  if (!o.out) throw sim::UsageError("lisn.run_bench needs an output directory (out=…)");
  std::error_code ec;
  std::filesystem::create_directories(*o.out, ec);
  if (ec) throw sim::UsageError("out=" + *o.out + ": cannot create the directory: " + ec.message());
  FirstError first;
  if (!factory.is_none()) {
    if (!PyCallable_Check(factory.ptr())) throw py::type_error("modulator: expected a lisn.Modulator subclass or a factory");
    o.backend = "python";
    const py::handle make = factory;  // the caller's frame keeps it alive for the run
    o.make_modulator = [make, &first](const sim::BenchJob&) -> std::unique_ptr<Modulator> {
      py::gil_scoped_acquire gil;
      try {
        return std::make_unique<RecordingPyModulator>(make(), first);  // one instance per episode
      } catch (...) {  // the factory's own exception, or a product without decide()
        std::lock_guard<std::mutex> lock(first.mutex);
        if (!first.error) first.error = std::current_exception();
        throw;
      }
    };
    bool any_slow_loop = false;
    for (const std::string& m : o.methods) any_slow_loop = any_slow_loop || MethodRegistry::global().at(m).hasSlowLoop();
    if (!any_slow_loop) throw py::value_error("modulator: none of the methods has a slow loop, so it would never be asked");
  }
  const sim::BenchTasks tasks = sim::loadBenchTasks(o);
  sim::BenchRun run;
  try {
    py::gil_scoped_release release;
    run = sim::runBench(o, tasks);
  } catch (const std::runtime_error&) {
    if (first.error) std::rethrow_exception(first.error);  // the Python exception, as raised
    throw;
  }
  {
    py::gil_scoped_release release;
    if (!quiet) sim::printBenchTables(o, run);
    sim::writeBenchOutputs(*o.out, o, run);
  }
  return run.interrupted;
}

void bindBench(py::module_& m) {
  m.def("_run_bench", &runBenchPython, py::arg("args"), py::arg("methods"), py::arg("modulator") = py::none(),
        py::arg("quiet") = false);
}

}  // namespace lisn::python

// SPDX-License-Identifier: Apache-2.0
#pragma once
// Modulators written in Python: the slow loop's Observation as a Python object, and the C++
// Modulator that calls a Python object's decide() and dispatches the tool calls it returns
// through the one ToolDispatcher (the VLM's envelope and validation).
#include <lisn/core/controller_params.hpp>
#include <lisn/modulation/modulator.hpp>
#include <lisn/modulation/tools.hpp>
#include <pybind11/pybind11.h>

#include <memory>
#include <string>
#include <vector>

namespace lisn::python {

namespace py = pybind11;

/// What a Python modulator's decide() is given: a copy of the request's Observation. Its data
/// stay readable after decide() returns; its perception tools, which read the episode's
/// perception, answer only while decide() runs (`building` is set).
struct PyObservation {
  Observation obs;
  ControllerParams params{};  // obs.params points here
  ToolDispatcher dispatcher;  // call_tool's: begun from `params` at the request
  Modulation* building = nullptr;  // the modulation decide() is building, while it runs
  std::vector<ToolOutcome> previous_results;  // the outcomes of the calls the last decide() returned

  explicit PyObservation(const Observation& o);
  PyObservation(const PyObservation&) = delete;
  PyObservation& operator=(const PyObservation&) = delete;
};

/// A Modulator whose decisions are a Python object's: `decide(observation)` returns the tool
/// calls to make (see the lisn.Modulator docstring for the forms accepted). Called on the
/// episode's thread; it takes the GIL for the call and gives it back.
class PyModulator final : public SyncModulator {
 public:
  explicit PyModulator(py::object decider);
  ~PyModulator() override;
  PyModulator(const PyModulator&) = delete;
  PyModulator& operator=(const PyModulator&) = delete;
  [[nodiscard]] std::string name() const override { return name_; }

 protected:
  Modulation compute(const Observation& obs) override;

 private:
  py::object decider_;
  std::string name_;
  ToolDispatcher dispatcher_;
  std::vector<ToolOutcome> last_outcomes_;
  int call_counter_ = 0;
};

/// One tool call from a Python value: a dict {"name", "arguments" (dict or JSON text), "id"?},
/// or a (name, arguments) pair. Throws py::type_error / py::value_error saying what is wrong.
ToolCall toolCallFrom(const py::handle& value, int index);

/// A ToolOutcome as a dict {"id", "name", "ok", "result"}.
py::dict outcomeDict(const ToolOutcome& o);

void bindModulators(py::module_& m);

}  // namespace lisn::python

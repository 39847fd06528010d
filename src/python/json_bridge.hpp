// SPDX-License-Identifier: Apache-2.0
#pragma once
// JSON text across the border: the C++ side speaks JSON text (tool arguments, metrics), Python
// speaks dicts. Python's own json module converts, so what a user passes is read as Python
// reads it. Call with the GIL held.
#include <pybind11/pybind11.h>

#include <string>

namespace lisn::python {

namespace py = pybind11;

inline py::object fromJson(const std::string& text) {
  // Leaked on purpose: a static py::object would be released after the interpreter is gone.
  static const auto* loads = new py::object(py::module_::import("json").attr("loads"));
  return (*loads)(text);
}

/// A dict or list as JSON text; a str is taken as JSON text already (as on the wire).
inline std::string toJson(const py::handle& value) {
  if (py::isinstance<py::str>(value)) return value.cast<std::string>();
  static const auto* dumps = new py::object(py::module_::import("json").attr("dumps"));
  return (*dumps)(value).cast<std::string>();
}

}  // namespace lisn::python

// SPDX-License-Identifier: Apache-2.0
#pragma once
#include <pybind11/pybind11.h>

#include <string>
#include <vector>

namespace lisn::python {

namespace py = pybind11;

/// Runs lisn_bench's flags `args` over `methods` (none: the flags') with `modulator` (a
/// zero-argument factory of Python modulators, or None for the flags' backend); returns
/// whether a signal interrupted it.
bool runBenchPython(const std::vector<std::string>& args, const std::vector<std::string>& methods, const py::object& modulator,
                    bool quiet);

void bindBench(py::module_& m);

}  // namespace lisn::python

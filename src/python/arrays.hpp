// SPDX-License-Identifier: Apache-2.0
#pragma once
// numpy arrays over C++ buffers without a copy: the vector moves onto the heap and a capsule
// frees it when numpy lets go of the array.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cstddef>
#include <utility>
#include <vector>

namespace lisn::python {

namespace py = pybind11;

/// `data` as a C-contiguous array of `shape` (its size must be the product of `shape`).
template <class T>
py::array_t<T> ownedArray(std::vector<T>&& data, std::vector<py::ssize_t> shape) {
  auto* owned = new std::vector<T>(std::move(data));
  py::capsule free_when_done(owned, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  return py::array_t<T>(std::move(shape), owned->data(), free_when_done);
}

}  // namespace lisn::python

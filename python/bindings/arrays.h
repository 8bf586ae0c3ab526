#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <string>

#include "core/base/types.h"

namespace evb::python {

/// A read-only (rows, columns) float64 view of a Python array argument. A C-contiguous float64
/// 2-D NumPy array is used in place (no copy); any other real-number array (float32, integers,
/// a strided slice, a nested list) is converted to a C-contiguous float64 copy the view holds.
/// Anything else (1-D or 3-D, complex, bool, strings, objects) is refused with a ValueError
/// naming the argument.
///
/// Threading: construct and destroy with the GIL held; rows() may be read without it.
class RowsView {
 public:
  RowsView(const pybind11::handle& object, const std::string& name);

  /// The rows, valid while this view lives.
  RowsRef rows() const { return map_; }
  Eigen::Index count() const { return map_.rows(); }
  Eigen::Index columns() const { return map_.cols(); }
  /// True when the view reads the argument's own memory (nothing was converted).
  bool borrowed() const { return borrowed_; }

 private:
  pybind11::array_t<double, pybind11::array::c_style> array_;
  Eigen::Map<const RowMatrix> map_{nullptr, 0, 0};
  bool borrowed_ = false;
};

/// A 1-D float64 argument of exactly `size` entries (an action), copied; ValueError otherwise.
Vector VectorArgument(const pybind11::handle& object, const std::string& name, Eigen::Index size);

/// New NumPy arrays holding copies of Eigen data (call with the GIL held).
pybind11::array_t<double> ToNumpy(const Vector& values);
pybind11::array_t<double> ToNumpy(const RowMatrix& values);

}  // namespace evb::python

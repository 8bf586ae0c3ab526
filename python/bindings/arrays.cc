#include "python/bindings/arrays.h"

#include <sstream>

#include "core/base/check.h"

namespace py = pybind11;

namespace evb::python {

namespace {
std::string ShapeText(const py::array& a) {
  std::ostringstream s;
  s << "(";
  for (py::ssize_t k = 0; k < a.ndim(); ++k) s << (k ? ", " : "") << a.shape(k);
  s << (a.ndim() == 1 ? ",)" : ")");
  return s.str();
}

// a NumPy array of real numbers (integers or floats) or a clear refusal; bool is refused because
// a mask passed by mistake would otherwise read as 0/1 rows
py::array RealArray(const py::handle& object, const std::string& name) {
  py::array a;
  if (py::isinstance<py::array>(object)) {
    a = py::reinterpret_borrow<py::array>(object);
  } else {
    try {
      a = py::module_::import("numpy").attr("asarray")(object);
    } catch (py::error_already_set&) {
      throw InputError(name + ": not an array of numbers");
    }
  }
  const char kind = a.dtype().kind();
  EVB_THROW_UNLESS(kind == 'f' || kind == 'i' || kind == 'u',
                   name << ": dtype " << py::str(a.dtype()).cast<std::string>()
                        << " is not a real number type (float64 expected)");
  return a;
}
}  // namespace

RowsView::RowsView(const py::handle& object, const std::string& name) {
  const py::array a = RealArray(object, name);
  EVB_THROW_UNLESS(a.ndim() == 2, name << " must be a 2-D array (rows, columns), got shape " << ShapeText(a));
  using Exact = py::array_t<double, py::array::c_style>;
  borrowed_ = py::isinstance<Exact>(a);
  // forcecast converts any real dtype and any layout; an exact match is returned as it is
  array_ = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
  if (!array_) {
    PyErr_Clear();
    throw InputError(name + ": could not be converted to float64");
  }
  new (&map_) Eigen::Map<const RowMatrix>(array_.data(), array_.shape(0), array_.shape(1));
}

Vector VectorArgument(const py::handle& object, const std::string& name, Eigen::Index size) {
  const py::array a = RealArray(object, name);
  EVB_THROW_UNLESS(a.ndim() == 1 && a.shape(0) == size,
                   name << " must be a 1-D array of " << size << " values, got shape " << ShapeText(a));
  const auto values = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
  if (!values) {
    PyErr_Clear();
    throw InputError(name + ": could not be converted to float64");
  }
  return Eigen::Map<const Vector>(values.data(), size);
}

py::array_t<double> ToNumpy(const Vector& values) {
  py::array_t<double> out(values.size());
  std::copy(values.data(), values.data() + values.size(), out.mutable_data());
  return out;
}

py::array_t<double> ToNumpy(const RowMatrix& values) {
  py::array_t<double> out({values.rows(), values.cols()});
  std::copy(values.data(), values.data() + values.size(), out.mutable_data());
  return out;
}

}  // namespace evb::python

// evb_native: the C++ side of the Python package evb (python/evb/__init__.py re-exports it).
#include <pybind11/pybind11.h>

#include "core/base/check.h"
#include "python/bindings/bindings.h"

namespace py = pybind11;

PYBIND11_MODULE(evb_native, m) {
  m.doc() = "EVB's fitting, scoring, reward client and environments (use the evb package)";
  // the C++ code's input errors carry the message the command-line tools print
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const evb::InputError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const evb::FormatError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });
  evb::python::BindModel(m);
  evb::python::BindClient(m);
  evb::python::BindEnvs(m);
}

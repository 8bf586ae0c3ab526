#pragma once

#include <pybind11/pybind11.h>

namespace evb::python {

/// Each adds one part of the evb_native module's API (python/evb_module.cc calls them in order).
/// fit, load, Model: fitting, scoring and model files.
void BindModel(pybind11::module_& m);
/// RewardClient and status: scoring through a running reward_server and reading its status.
void BindClient(pybind11::module_& m);
/// Env and VecEnv: the project's MuJoCo environments, one or n stepped on C++ threads.
void BindEnvs(pybind11::module_& m);

}  // namespace evb::python

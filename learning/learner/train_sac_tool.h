#pragma once

#include <ostream>

namespace evb::learner {

/// train_sac, callable in-process: SAC on one environment from a model file's reward (or the
/// true reward). Returns the exit code: 0 success, 2 bad input or options, 1 internal error.
int RunTrainSac(int argc, const char* const* argv, std::ostream& out, std::ostream& err);

}  // namespace evb::learner

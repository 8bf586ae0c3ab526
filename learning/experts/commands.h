#pragma once

#include <ostream>

namespace evb::experts {

/// The expert tools, callable in-process (the tests run them this way). Each returns the process
/// exit code: 0 success, 2 bad input or options (message on err), 1 internal error.
int RunTrainExpert(int argc, const char* const* argv, std::ostream& out, std::ostream& err);
int RunCollectDemos(int argc, const char* const* argv, std::ostream& out, std::ostream& err);

}  // namespace evb::experts

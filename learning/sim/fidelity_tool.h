#pragma once

#include <ostream>

namespace evb::sim {

/// The sim_fidelity command, callable in-process (tests run it this way). Returns the exit code:
/// 0 success, 2 bad input or options (message on err), 1 internal error (e.g. a MuJoCo warning).
int RunSimFidelity(int argc, const char* const* argv, std::ostream& out, std::ostream& err);

}  // namespace evb::sim

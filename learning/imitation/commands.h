#pragma once

#include <ostream>

namespace evb::imitation {

/// imitate, callable in-process (the tests run it this way). Returns the exit code: 0 done (or
/// already finished), 2 bad input, 3 the run failed on the way and checkpointed (run it again to
/// resume), 1 internal error.
int RunImitate(int argc, const char* const* argv, std::ostream& out, std::ostream& err);

}  // namespace evb::imitation

#pragma once

#include <ostream>

namespace evb::workers {

/// rollout_worker, callable in-process: serves policy updates until SIGTERM / SIGINT (then exits
/// 0). Returns the exit code: 0 success, 2 bad input or options (or no reward_server reachable at
/// start), 3 a reward or environment failure, 1 internal error.
int RunRolloutWorker(int argc, const char* const* argv, std::ostream& out, std::ostream& err);

}  // namespace evb::workers

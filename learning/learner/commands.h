#pragma once

#include <ostream>

namespace evb::learner {

/// train_imitation, callable in-process: the learner; spawns its rollout_worker processes unless
/// --no-spawn. Returns the exit code: 0 success, 2 bad input or options (or no reward_server
/// reachable at start), 3 an iteration could not be collected (a worker's reward or environment
/// failure, or batches missing at the deadline), 1 internal error.
int RunTrainImitation(int argc, const char* const* argv, std::ostream& out, std::ostream& err);

}  // namespace evb::learner

#pragma once

#include <ostream>

namespace evb::workers {

/// The rollout tools, callable in-process. Each returns the exit code: 0 success, 2 bad input or
/// options (or no reward_server reachable at start), 3 an iteration could not be collected (a
/// worker's reward or environment failure, or batches missing at the deadline), 1 internal error.
///
/// rollout_worker: serves policy updates until SIGTERM / SIGINT (then exits 0).
int RunRolloutWorker(int argc, const char* const* argv, std::ostream& out, std::ostream& err);
/// train_imitation: the learner; spawns its rollout_worker processes unless --no-spawn.
int RunTrainImitation(int argc, const char* const* argv, std::ostream& out, std::ostream& err);

}  // namespace evb::workers

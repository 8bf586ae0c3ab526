#pragma once

#include <cstdint>
#include <string>

namespace evb::workers {

/// Default channels of the learner / rollout worker traffic (docs/workers.md).
inline constexpr const char* kDefaultPolicyChannel = "EVB_POLICY_UPDATE";
inline constexpr const char* kDefaultBatchChannel = "EVB_ROLLOUT_BATCH";

/// Where policy updates and rollout batches travel, derived from the reward request URL: a udpm
/// URL's port plus 2 (policy updates, learner to workers) and plus 3 (rollout batches, workers to
/// learner), so rollout traffic never lands on the reward server's request or reply port (LCM
/// delivers every group of a port to every subscriber of that port). Other providers (memq://)
/// are used unchanged for both.
struct RolloutUrls {
  std::string policy_url;
  std::string batch_url;
};

/// The rollout URLs for a reward request URL (protocol::ResolveLcmUrl's result). Throws
/// InputError for a udpm URL without a valid port or one too high to add 3.
RolloutUrls RolloutUrlsFor(const std::string& reward_url);

/// Steps worker k of n collects when an iteration has `total` steps: total / n, plus one for the
/// first total % n workers (the shares add up to total). Throws InputError unless 0 <= k < n and
/// total >= n.
int StepsForWorker(int total, int n, int k);

/// The seed of worker k's generator for one iteration of a run seeded with `seed` (the worker's
/// own --seed mixed in as `worker_seed`): SplitMix64 over the four, so batches depend only on the
/// run, the worker, the iteration and the episode the worker carries over.
uint64_t IterationSeed(uint64_t seed, int worker_id, int64_t iteration, uint64_t worker_seed);

}  // namespace evb::workers

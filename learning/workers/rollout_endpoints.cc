#include "learning/workers/rollout_endpoints.h"

#include "core/base/check.h"
#include "protocol/endpoints.h"

namespace evb::workers {

RolloutUrls RolloutUrlsFor(const std::string& reward_url) {
  return {protocol::UrlWithPortOffset(reward_url, 2), protocol::UrlWithPortOffset(reward_url, 3)};
}

int StepsForWorker(int total, int n, int k) {
  EVB_THROW_UNLESS(n >= 1 && k >= 0 && k < n, "worker id " << k << " is not in [0, " << n << ")");
  EVB_THROW_UNLESS(total >= n,
                   total << " steps cannot be split over " << n << " workers (one step each at least)");
  return total / n + (k < total % n ? 1 : 0);
}

uint64_t IterationSeed(uint64_t seed, int worker_id, int64_t iteration, uint64_t worker_seed) {
  // splitmix64 steps, one per input
  uint64_t x = 0x9E3779B97F4A7C15ULL;
  for (const uint64_t v :
       {seed, static_cast<uint64_t>(worker_id), static_cast<uint64_t>(iteration), worker_seed}) {
    x += v + 0x9E3779B97F4A7C15ULL;
    uint64_t z = x;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    x = z ^ (z >> 31);
  }
  return x;
}

}  // namespace evb::workers

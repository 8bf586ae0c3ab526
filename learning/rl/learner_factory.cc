#include "learning/rl/learner_factory.h"

#include "core/base/check.h"

namespace evb::rl {

namespace {
void CheckAlgo(const std::string& algo) {
  EVB_THROW_UNLESS(algo == "trpo" || algo == "ppo", "the learner must be trpo or ppo, got '" << algo << "'");
}
}  // namespace

LearnerSettings DefaultLearnerSettings(const std::string& algo) {
  CheckAlgo(algo);
  LearnerSettings s;
  s.algo = algo;
  if (algo == "ppo") {
    s.policy = PpoPolicyOptions();
    s.value = PpoValueOptions();
  }
  return s;
}

Learner MakeLearner(const LearnerSettings& settings, int obs_dim, int act_dim, uint64_t seed) {
  CheckAlgo(settings.algo);
  Learner learner;
  learner.agent = Agent::Make(obs_dim, act_dim, settings.policy, settings.value, seed);
  if (settings.algo == "trpo")
    learner.updater = std::make_unique<TrpoUpdater>(settings.trpo);
  else
    learner.updater = std::make_unique<PpoUpdater>(settings.ppo);
  return learner;
}

}  // namespace evb::rl

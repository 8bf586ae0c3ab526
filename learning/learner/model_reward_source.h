#pragma once

#include <string>

#include "core/model.h"
#include "learning/rl/rollout.h"

namespace evb::learner {

/// A reward source scoring rows in process with a fitted support model (the reward reward_server
/// would serve for it: RewardModel::Score's reward column), named "model NAME".
class ModelRewardSource : public rl::RewardSource {
 public:
  /// Scores with model, which must outlive the source.
  ModelRewardSource(std::string name, const RewardModel& model);
  std::string name() const override { return "model " + name_; }
  /// One reward per row of [obs, act]; InputError on a width mismatch or a non-finite reward.
  void Rewards(RowsRef obs, RowsRef act, Vector* rewards) override;

 private:
  std::string name_;
  const RewardModel& model_;
  Vector omega_;
};

}  // namespace evb::learner

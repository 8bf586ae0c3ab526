#include "learning/learner/model_reward_source.h"

#include <utility>

#include "core/base/check.h"

namespace evb::learner {

ModelRewardSource::ModelRewardSource(std::string name, const RewardModel& model)
    : name_(std::move(name)), model_(model) {}

void ModelRewardSource::Rewards(RowsRef obs, RowsRef act, Vector* rewards) {
  EVB_THROW_UNLESS(obs.cols() + act.cols() == model_.dim(),
                   "model " << name_ << " scores " << model_.dim() << "-wide rows, got " << obs.cols() << " + "
                            << act.cols());
  model_.Score(ConcatRows(obs, act), &omega_, rewards);
  EVB_THROW_UNLESS(rewards->size() == obs.rows() && rewards->allFinite(),
                   "model " << name_ << " gave a non-finite reward");
}

}  // namespace evb::learner

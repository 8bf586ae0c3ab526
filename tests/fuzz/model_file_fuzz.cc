// Fuzz harness: model-file bytes. Deserialising must either give a model that scores, or throw
// FormatError / InputError naming the problem; never crash or allocate what a field claims.
#include <cmath>

#include "core/base/check.h"
#include "core/model.h"
#include "tests/fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::vector<uint8_t> bytes(data, data + size);
  try {
    const evb::RewardModel model = evb::RewardModel::Deserialize(bytes);
    // a model that loads must score a row of its width
    evb::RowMatrix row = evb::RowMatrix::Zero(1, model.info().obs_dim + model.info().act_dim);
    evb::Vector omega, reward;
    model.Score(row, &omega, &reward);
    EVB_DEMAND(omega.size() == 1);
  } catch (const evb::FormatError&) {
  } catch (const evb::InputError&) {
  }
  return 0;
}

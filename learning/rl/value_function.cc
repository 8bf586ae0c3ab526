#include "learning/rl/value_function.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/base/check.h"
#include "learning/rl/gaussian_policy.h"

namespace evb::rl {

namespace {
// "VFN1" little-endian: the record tag written by Save
constexpr uint32_t kValueTag = 0x314e4656;
}  // namespace

RowMatrix GatherRows(RowsRef m, const std::vector<Eigen::Index>& order, size_t begin, size_t end) {
  RowMatrix out(static_cast<Eigen::Index>(end - begin), m.cols());
  for (size_t k = begin; k < end; ++k) out.row(static_cast<Eigen::Index>(k - begin)) = m.row(order[k]);
  return out;
}

Vector GatherEntries(const Vector& v, const std::vector<Eigen::Index>& order, size_t begin, size_t end) {
  Vector out(static_cast<Eigen::Index>(end - begin));
  for (size_t k = begin; k < end; ++k) out[static_cast<Eigen::Index>(k - begin)] = v[order[k]];
  return out;
}

ValueFunction::ValueFunction(int obs_dim, const ValueOptions& options, uint64_t seed) : options_(options) {
  EVB_THROW_UNLESS(obs_dim >= 1, "a value function needs obs_dim >= 1, got " << obs_dim);
  EVB_THROW_UNLESS(
      options.epochs >= 0 && options.minibatch >= 1,
      "value epochs must be >= 0 and minibatch >= 1, got " << options.epochs << " and " << options.minibatch);
  net_ = MakeHiddenMlp(obs_dim, options.hidden, 1, options.activation);
  net_.InitializeNormc(seed, 1.0, 1.0);
  nn::AdamOptions adam;
  adam.learning_rate = options.learning_rate;
  adam_ = nn::Adam(net_.num_params(), adam);
}

Vector ValueFunction::Predict(RowsRef z) const { return net_.Forward(z).col(0); }

double ValueFunction::MeanSquaredError(RowsRef z, const Vector& targets, Vector* grad) const {
  EVB_THROW_UNLESS(
      targets.size() == z.rows() && z.rows() > 0,
      "value regression needs one target per row, got " << targets.size() << " for " << z.rows() << " rows");
  nn::MlpWorkspace ws;
  const Vector residual = net_.Forward(z, ws).col(0) - targets;
  const auto n = static_cast<double>(z.rows());
  if (grad != nullptr) {
    // d/dV mean (V - t)^2 = 2 (V - t) / n
    grad->resize(net_.num_params());
    const RowMatrix d_out = residual * (2.0 / n);
    net_.Backward(ws, d_out, *grad);
  }
  return residual.squaredNorm() / n;
}

double ValueFunction::Fit(RowsRef z, const Vector& targets, Rng& rng) {
  EVB_THROW_UNLESS(targets.size() == z.rows() && z.rows() > 0, "value fit needs one target per row, got "
                                                                   << targets.size() << " for " << z.rows()
                                                                   << " rows");
  const auto n = static_cast<size_t>(z.rows());
  const size_t mb = std::min(n, static_cast<size_t>(options_.minibatch));
  Vector grad(net_.num_params());
  for (int epoch = 0; epoch < options_.epochs; ++epoch) {
    // shuffled full minibatches (baselines drops the final partial one)
    const std::vector<Eigen::Index> order = RandomPermutation(z.rows(), rng);
    for (size_t begin = 0; begin + mb <= n; begin += mb) {
      MeanSquaredError(GatherRows(z, order, begin, begin + mb),
                       GatherEntries(targets, order, begin, begin + mb), &grad);
      adam_.Step(net_.mutable_params(), grad);
    }
  }
  return MeanSquaredError(z, targets);
}

void ValueFunction::Save(ByteWriter& out) const {
  out.Put<uint32_t>(kValueTag);
  out.Put<double>(options_.learning_rate);
  out.Put<int32_t>(options_.epochs);
  out.Put<int32_t>(options_.minibatch);
  net_.Save(out);
  adam_.Save(out);
}

ValueFunction ValueFunction::Load(ByteReader& in) {
  if (in.Get<uint32_t>() != kValueTag) throw FormatError("corrupt: value function record tag not found");
  ValueFunction v;
  v.options_.learning_rate = in.Get<double>();
  v.options_.epochs = in.Get<int32_t>();
  v.options_.minibatch = in.Get<int32_t>();
  if (v.options_.epochs < 0 || v.options_.minibatch < 1)
    throw FormatError("corrupt: value function schedule out of range");
  v.net_ = nn::Mlp::Load(in);
  if (v.net_.output_dim() != 1)
    throw FormatError("corrupt: value network has " + std::to_string(v.net_.output_dim()) +
                      " outputs, expected 1");
  v.adam_ = nn::Adam::Load(in);
  if (v.adam_.num_params() != v.net_.num_params())
    throw FormatError("corrupt: value optimiser state does not match the network");
  // hidden widths and activation from the loaded network, for options() to describe it
  v.options_.hidden.assign(v.net_.sizes().begin() + 1, v.net_.sizes().end() - 1);
  v.options_.activation = v.net_.activations().front();
  return v;
}

}  // namespace evb::rl

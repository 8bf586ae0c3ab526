#include "core/estimators/red.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <random>
#include <sstream>
#include <utility>

#include <tbb/parallel_for.h>

#include "core/base/check.h"
#include "core/registry.h"
#include "core/nn/adam.h"

namespace evb {

namespace {

// "RED1" little-endian, then the payload version
constexpr uint32_t kRedTag = 0x31444552;
constexpr uint32_t kRedVersion = 1;
constexpr int kMaxEpochs = 100000;
constexpr int kMaxBatch = 1 << 20;
constexpr double kMinLr = 1e-8;
constexpr double kMaxLr = 1.0;

// splitmix64 of (seed, stream): independent seeds for every network and shuffle
uint64_t DeriveSeed(uint64_t seed, uint64_t stream) {
  uint64_t z = seed + 0x9E3779B97F4A7C15ull * (stream + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// first out-of-range option, phrased like EstimatorOptions' errors; empty when all are valid
std::string RangeProblem(const RedOptions& o) {
  std::ostringstream msg;
  auto check = [&](const char* name, int64_t v, int64_t lo, int64_t hi) {
    if (msg.tellp() == 0 && (v < lo || v > hi))
      msg << "--" << name << " " << v << " is out of range [" << lo << ", " << hi << "]";
  };
  check("hidden", o.hidden, 1, RedOptions::kMaxWidth);
  check("predictor-layers", o.predictor_layers, 1, RedOptions::kMaxLayers);
  check("target-width", o.target_width, 1, RedOptions::kMaxWidth);
  check("target-layers", o.target_layers, 1, RedOptions::kMaxLayers);
  check("outputs", o.outputs, 1, RedOptions::kMaxWidth);
  check("ensemble", o.ensemble, 1, 64);
  check("epochs", o.epochs, 1, kMaxEpochs);
  check("batch", o.batch, 1, kMaxBatch);
  if (msg.tellp() == 0 && !(o.lr >= kMinLr && o.lr <= kMaxLr))
    msg << "--lr " << o.lr << " is out of range [" << kMinLr << ", " << kMaxLr << "]";
  return msg.str();
}

// hidden layers of leaky ReLU, then a linear output layer (RED's build_graph)
nn::Mlp MakeNetwork(int input, int width, int layers, int outputs) {
  std::vector<int> sizes{input};
  std::vector<nn::Activation> acts;
  for (int l = 0; l < layers; ++l) {
    sizes.push_back(width);
    acts.push_back(nn::Activation::kLeakyRelu);
  }
  sizes.push_back(outputs);
  acts.push_back(nn::Activation::kLinear);
  return nn::Mlp(std::move(sizes), std::move(acts), Red::kLeakySlope);
}

bool SameArchitecture(const nn::Mlp& a, const nn::Mlp& b) {
  return a.sizes() == b.sizes() && a.activations() == b.activations() &&
         a.leaky_slope() == b.leaky_slope();
}

}  // namespace

RedOptions RedOptions::Parse(const EstimatorOptions& options) {
  RedOptions r;
  r.hidden = static_cast<int>(options.GetInt("hidden", r.hidden, 1, kMaxWidth));
  r.predictor_layers =
      static_cast<int>(options.GetInt("predictor-layers", r.predictor_layers, 1, kMaxLayers));
  r.target_width = static_cast<int>(options.GetInt("target-width", r.target_width, 1, kMaxWidth));
  r.target_layers =
      static_cast<int>(options.GetInt("target-layers", r.target_layers, 1, kMaxLayers));
  r.outputs = static_cast<int>(options.GetInt("outputs", r.outputs, 1, kMaxWidth));
  r.ensemble = static_cast<int>(options.GetInt("ensemble", r.ensemble, 1, 64));
  r.epochs = static_cast<int>(options.GetInt("epochs", r.epochs, 1, kMaxEpochs));
  r.batch = static_cast<int>(options.GetInt("batch", r.batch, 1, kMaxBatch));
  r.lr = options.GetDouble("lr", r.lr, kMinLr, kMaxLr);
  r.raw = options.GetFlag("raw");
  return r;
}

Red::Red(const RedOptions& options) : options_(options) {
  const std::string problem = RangeProblem(options_);
  EVB_THROW_UNLESS(problem.empty(), problem);
}

void Red::Fit(const RowMatrix& rows, uint64_t seed) {
  EVB_THROW_UNLESS(rows.rows() >= 1 && rows.cols() >= 1,
                   "red needs at least one row and one column, got " << rows.rows() << " x "
                                                                     << rows.cols());
  EVB_THROW_UNLESS(rows.cols() <= nn::Mlp::kMaxWidth,
                   "red supports at most " << nn::Mlp::kMaxWidth << " columns, got " << rows.cols());
  EVB_THROW_UNLESS(rows.allFinite(), "red: the expert rows contain a non-finite value");
  const auto start = std::chrono::steady_clock::now();
  const int d = static_cast<int>(rows.cols());
  const int members = options_.ensemble;

  // frozen random targets f_k and predictors f_hat_k, glorot-uniform, zero biases
  targets_.clear();
  predictors_.clear();
  for (int k = 0; k < members; ++k) {
    targets_.push_back(MakeNetwork(d, options_.target_width, options_.target_layers, options_.outputs));
    targets_.back().InitializeGlorotUniform(DeriveSeed(seed, 3 * k));
    predictors_.push_back(MakeNetwork(d, options_.hidden, options_.predictor_layers, options_.outputs));
    predictors_.back().InitializeGlorotUniform(DeriveSeed(seed, 3 * k + 1));
  }
  dim_ = d;
  seed_ = seed;
  fit_rows_ = rows.rows();
  PreparePrecision();  // the in-sample scores below use the model's precision
  initial_omega_ = Score(rows).mean();

  // eq. 2 per member (independent, so members train in parallel and stay deterministic)
  std::vector<double> losses(members, 0.0);
  tbb::parallel_for(0, members, [&](int k) {
    const RowMatrix target_out = targets_[k].Forward(rows);
    losses[k] = TrainPredictor(k, rows, target_out, DeriveSeed(seed, 3 * k + 2));
  });
  final_loss_ = std::accumulate(losses.begin(), losses.end(), 0.0) / members;
  PreparePrecision();  // the trained predictors
  final_omega_ = Score(rows).mean();
  fit_seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

double Red::TrainPredictor(int k, const RowMatrix& rows, const RowMatrix& target_out, uint64_t seed) {
  nn::Mlp& net = predictors_[k];
  nn::AdamOptions adam_options;
  adam_options.learning_rate = options_.lr;
  nn::Adam adam(net.num_params(), adam_options);
  const Eigen::Index n = rows.rows(), d = rows.cols(), outputs = target_out.cols();
  const Eigen::Index batch = std::min<Eigen::Index>(options_.batch, n);

  // one buffer set for full batches and one for the final partial batch: no reallocation
  struct Buffers {
    RowMatrix x, t, dy;
    nn::MlpWorkspace ws;
  };
  Buffers full, tail;
  Vector grad(net.num_params());
  std::vector<Eigen::Index> perm(n);
  std::iota(perm.begin(), perm.end(), Eigen::Index{0});
  std::mt19937_64 rng(seed);
  auto params = net.mutable_params();
  double epoch_loss = 0.0;

  for (int epoch = 0; epoch < options_.epochs; ++epoch) {
    // reshuffle (fisher-yates; the modulo bias is below n / 2^64)
    for (Eigen::Index i = n - 1; i > 0; --i)
      std::swap(perm[i], perm[rng() % static_cast<uint64_t>(i + 1)]);
    epoch_loss = 0.0;
    for (Eigen::Index begin = 0; begin < n; begin += batch) {
      const Eigen::Index b = std::min(batch, n - begin);
      Buffers& buf = b == batch ? full : tail;
      buf.x.resize(b, d);
      buf.t.resize(b, outputs);
      for (Eigen::Index i = 0; i < b; ++i) {
        buf.x.row(i) = rows.row(perm[begin + i]);
        buf.t.row(i) = target_out.row(perm[begin + i]);
      }
      // loss = mean over batch and outputs of (f_hat(x) - f(x))^2; dL/dy = 2 (f_hat - f) / (b m)
      const RowMatrix& y = net.Forward(buf.x, buf.ws);
      buf.dy = y - buf.t;
      epoch_loss += buf.dy.squaredNorm() / static_cast<double>(outputs);
      buf.dy *= 2.0 / static_cast<double>(b * outputs);
      net.Backward(buf.ws, buf.dy, grad);
      adam.Step(params, grad);
    }
    epoch_loss /= static_cast<double>(n);
  }
  return epoch_loss;
}

void Red::PreparePrecision() {
  targets_f_.clear();
  predictors_f_.clear();
  if (precision() != Precision::kFloat32) return;
  for (const nn::Mlp& t : targets_) targets_f_.emplace_back(t);
  for (const nn::Mlp& p : predictors_) predictors_f_.emplace_back(p);
}

void Red::ScoreBlockFloat32(RowsRef rows, Eigen::Ref<Vector> omega) const {
  // eq. 3 as in ScoreBlock, the networks in float32; each row's squares summed in order over the
  // outputs (a plain loop: no vectorised reduction whose order would depend on the row's address)
  EVB_DEMAND(targets_f_.size() == targets_.size() && predictors_f_.size() == predictors_.size());
  const RowMatrixF x = rows.cast<float>();
  nn::MlpFloat32::Workspace ws_target, ws_predictor;
  omega.setZero();
  const double inv_outputs = 1.0 / static_cast<double>(options_.outputs);
  for (size_t k = 0; k < targets_f_.size(); ++k) {
    const RowMatrixF& f = targets_f_[k].Forward(x.data(), x.rows(), x.cols(), ws_target);
    const RowMatrixF& f_hat = predictors_f_[k].Forward(x.data(), x.rows(), x.cols(), ws_predictor);
    for (Eigen::Index r = 0; r < x.rows(); ++r) {
      float sum = 0.0f;
      for (int j = 0; j < options_.outputs; ++j) {
        const float d = f_hat(r, j) - f(r, j);
        sum += d * d;
      }
      omega[r] += static_cast<double>(sum) * inv_outputs;
    }
  }
  omega /= static_cast<double>(targets_f_.size());
}

void Red::ScoreBlock(RowsRef rows, Eigen::Ref<Vector> omega) const {
  if (precision() == Precision::kFloat32) {
    ScoreBlockFloat32(rows, omega);
    return;
  }
  // eq. 3: Omega = (1/K) sum_k mean over outputs of (f_hat_k(x) - f_k(x))^2
  nn::MlpWorkspace ws_target, ws_predictor;
  omega.setZero();
  const double inv_outputs = 1.0 / static_cast<double>(options_.outputs);
  for (size_t k = 0; k < targets_.size(); ++k) {
    const RowMatrix& f = targets_[k].Forward(rows, ws_target);
    const RowMatrix& f_hat = predictors_[k].Forward(rows, ws_predictor);
    omega += (f_hat - f).rowwise().squaredNorm() * inv_outputs;
  }
  omega /= static_cast<double>(targets_.size());
}

void Red::Save(ByteWriter& out) const {
  EVB_THROW_UNLESS(dim_ > 0, "red: cannot save an unfitted estimator");
  out.Put<uint32_t>(kRedTag);
  out.Put<uint32_t>(kRedVersion);
  for (int v : {options_.hidden, options_.predictor_layers, options_.target_width,
                options_.target_layers, options_.outputs, options_.ensemble, options_.epochs,
                options_.batch})
    out.Put<int32_t>(v);
  out.Put<double>(options_.lr);
  out.Put<uint8_t>(options_.raw ? 1 : 0);
  out.Put<uint64_t>(seed_);
  out.Put<int32_t>(dim_);
  out.Put<int64_t>(fit_rows_);
  for (double v : {initial_omega_, final_omega_, final_loss_, fit_seconds_}) out.Put<double>(v);
  for (size_t k = 0; k < targets_.size(); ++k) {
    targets_[k].Save(out);
    predictors_[k].Save(out);
  }
}

void Red::Load(ByteReader& in) {
  if (in.Get<uint32_t>() != kRedTag) throw FormatError("corrupt: red payload tag not found");
  const uint32_t version = in.Get<uint32_t>();
  if (version != kRedVersion)
    throw FormatError("red payload version " + std::to_string(version) + " is not supported (expected " +
                      std::to_string(kRedVersion) + ")");
  RedOptions o;
  for (int* v : {&o.hidden, &o.predictor_layers, &o.target_width, &o.target_layers, &o.outputs,
                 &o.ensemble, &o.epochs, &o.batch})
    *v = in.Get<int32_t>();
  o.lr = in.Get<double>();
  const uint8_t raw = in.Get<uint8_t>();
  if (raw > 1) throw FormatError("corrupt: red raw flag " + std::to_string(raw));
  o.raw = raw == 1;
  const std::string problem = RangeProblem(o);
  if (!problem.empty()) throw FormatError("corrupt red options: " + problem);

  Red r(o);
  r.seed_ = in.Get<uint64_t>();
  r.dim_ = in.Get<int32_t>();
  if (r.dim_ < 1 || r.dim_ > nn::Mlp::kMaxWidth)
    throw FormatError("corrupt: red input dimension " + std::to_string(r.dim_));
  r.fit_rows_ = in.Get<int64_t>();
  if (r.fit_rows_ < 1) throw FormatError("corrupt: red fit row count " + std::to_string(r.fit_rows_));
  for (double* v : {&r.initial_omega_, &r.final_omega_, &r.final_loss_, &r.fit_seconds_}) {
    *v = in.Get<double>();
    if (!std::isfinite(*v)) throw FormatError("corrupt: non-finite red fit diagnostic");
  }
  // every network must have exactly the architecture the options describe
  const nn::Mlp target_shape = MakeNetwork(r.dim_, o.target_width, o.target_layers, o.outputs);
  const nn::Mlp predictor_shape = MakeNetwork(r.dim_, o.hidden, o.predictor_layers, o.outputs);
  for (int k = 0; k < o.ensemble; ++k) {
    r.targets_.push_back(nn::Mlp::Load(in));
    if (!SameArchitecture(r.targets_.back(), target_shape))
      throw FormatError("corrupt: red target network " + std::to_string(k) +
                        " does not match the stored options");
    r.predictors_.push_back(nn::Mlp::Load(in));
    if (!SameArchitecture(r.predictors_.back(), predictor_shape))
      throw FormatError("corrupt: red predictor network " + std::to_string(k) +
                        " does not match the stored options");
  }
  const Precision precision = this->precision();  // the arithmetic chosen for this estimator stays
  *this = std::move(r);
  set_precision(precision);
}

Description Red::Describe() const {
  Description d;
  d.emplace_back("estimator", std::string("red (random expert distillation)"));
  d.emplace_back("hidden", int64_t{options_.hidden});
  d.emplace_back("predictor_layers", int64_t{options_.predictor_layers});
  d.emplace_back("target_width", int64_t{options_.target_width});
  d.emplace_back("target_layers", int64_t{options_.target_layers});
  d.emplace_back("outputs", int64_t{options_.outputs});
  d.emplace_back("ensemble", int64_t{options_.ensemble});
  d.emplace_back("epochs", int64_t{options_.epochs});
  d.emplace_back("batch", int64_t{options_.batch});
  d.emplace_back("lr", options_.lr);
  d.emplace_back("activation", std::string("leaky_relu(0.2) hidden, linear output"));
  d.emplace_back("init", std::string("glorot-uniform weights, zero biases"));
  d.emplace_back("input", std::string(options_.raw ? "raw rows" : "standardised rows"));
  if (dim_ == 0) {
    d.emplace_back("fitted", std::string("no"));
    return d;
  }
  Eigen::Index params = 0;
  for (const auto& p : predictors_) params += p.num_params();
  d.emplace_back("dim", int64_t{dim_});
  d.emplace_back("rows", fit_rows_);
  d.emplace_back("seed", std::to_string(seed_));
  d.emplace_back("trained_parameters", static_cast<int64_t>(params));
  d.emplace_back("initial_in_sample_omega", initial_omega_);
  d.emplace_back("final_in_sample_omega", final_omega_);
  d.emplace_back("final_epoch_loss", final_loss_);
  d.emplace_back("fit_seconds", fit_seconds_);
  return d;
}

std::unique_ptr<SupportEstimator> Red::CloneUnfitted() const {
  return std::make_unique<Red>(options_);
}

std::unique_ptr<SupportEstimator> MakeRed(const EstimatorOptions& options) {
  return std::make_unique<Red>(RedOptions::Parse(options));
}

}  // namespace evb

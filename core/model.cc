#include "core/model.h"

#include <cmath>
#include <cstring>

#include "core/base/check.h"
#include "core/registry.h"

namespace evb {

namespace {
constexpr char kMagic[8] = {'E', 'V', 'B', 'M', 'O', 'D', 'E', 'L'};
}  // namespace

RewardModel::RewardModel(Standardizer standardizer, std::unique_ptr<SupportEstimator> estimator,
                         RewardTransform transform, ModelInfo info)
    : standardizer_(std::move(standardizer)),
      estimator_(std::move(estimator)),
      transform_(transform),
      info_(std::move(info)) {
  EVB_DEMAND(estimator_ != nullptr);
  EVB_DEMAND(standardizer_.dim() == dim());
}

void RewardModel::Score(RowsRef rows, Vector* omega, Vector* reward) const {
  EVB_THROW_UNLESS(rows.cols() == dim(), "rows have " << rows.cols() << " columns but the model expects "
                                                      << dim() << " (obs " << info_.obs_dim << " + act "
                                                      << info_.act_dim << ")");
  omega->resize(rows.rows());
  if (standardizer_.is_identity()) {
    estimator_->Score(rows, *omega);
  } else {
    estimator_->Score(standardizer_.Apply(rows), *omega);
  }
  *reward = transform_.Apply(*omega);
}

void RewardModel::set_info(ModelInfo info) {
  EVB_DEMAND(info.obs_dim + info.act_dim == dim());
  info_ = std::move(info);
}

std::vector<uint8_t> RewardModel::Serialize() const {
  ByteWriter payload;
  payload.PutString(estimator_->kind());
  payload.Put<int32_t>(info_.obs_dim);
  payload.Put<int32_t>(info_.act_dim);
  payload.Put<uint64_t>(info_.seed);
  payload.Put<int64_t>(info_.fit_rows);
  payload.Put<int32_t>(info_.traj_len);
  payload.Put<double>(info_.fit_seconds);
  payload.PutString(info_.tau_rule);
  payload.Put<double>(info_.calibration_q);
  payload.Put<double>(info_.calibration_r);
  payload.PutDoubles(info_.held_out_reward_quantiles);
  payload.PutDoubles(info_.in_sample_reward_quantiles);
  standardizer_.Save(payload);
  payload.Put<double>(transform_.tau);
  payload.Put<double>(transform_.power);
  ByteWriter est;
  estimator_->Save(est);
  payload.PutBytes(est.bytes());
  payload.Put<uint8_t>(static_cast<uint8_t>(estimator_->precision()));  // version 2

  return FrameWithChecksum(kMagic, kFormatVersion, payload.bytes());
}

RewardModel RewardModel::Deserialize(const std::vector<uint8_t>& bytes) {
  const FramePayload frame = ReadFrame(bytes, kMagic, "model file", kFormatVersion,
                                       "; refit the model with this build's reward_fit", true, kOldestFormatVersion);

  ByteReader in(frame.data, frame.size);
  const std::string kind = in.GetString();
  std::unique_ptr<SupportEstimator> estimator;
  try {
    estimator = MakeEmptyEstimator(kind);
  } catch (const InputError&) {
    throw FormatError("unknown estimator kind '" + kind + "' in the model file");
  }
  ModelInfo info;
  info.obs_dim = in.Get<int32_t>();
  info.act_dim = in.Get<int32_t>();
  info.seed = in.Get<uint64_t>();
  info.fit_rows = in.Get<int64_t>();
  info.traj_len = in.Get<int32_t>();
  info.fit_seconds = in.Get<double>();
  info.tau_rule = in.GetString();
  info.calibration_q = in.Get<double>();
  info.calibration_r = in.Get<double>();
  info.held_out_reward_quantiles = in.GetDoubles();
  info.in_sample_reward_quantiles = in.GetDoubles();
  if (info.obs_dim < 0 || info.act_dim < 0 || info.obs_dim + info.act_dim <= 0)
    throw FormatError("corrupt: dimensions obs " + std::to_string(info.obs_dim) + " act " + std::to_string(info.act_dim));
  Standardizer standardizer = Standardizer::Load(in);
  RewardTransform transform;
  transform.tau = in.Get<double>();
  transform.power = in.Get<double>();
  if (!(transform.tau >= 0) || !std::isfinite(transform.tau) || !(transform.power > 0))
    throw FormatError("corrupt: reward transform tau " + std::to_string(transform.tau));
  const std::vector<uint8_t> est_bytes = in.GetBytes();
  Precision precision = Precision::kFloat64;
  if (frame.version >= 2) {
    const auto code = in.Get<uint8_t>();
    if (code > static_cast<uint8_t>(Precision::kFloat32))
      throw FormatError("corrupt: unknown precision code " + std::to_string(code));
    precision = static_cast<Precision>(code);
  }
  in.ExpectEnd();
  ByteReader est_in(est_bytes);
  try {
    estimator->Load(est_in);
  } catch (const InputError& e) {
    throw FormatError(std::string("corrupt estimator payload: ") + e.what());
  }
  est_in.ExpectEnd();
  try {
    estimator->set_precision(precision);
  } catch (const InputError& e) {
    throw FormatError(std::string("corrupt: ") + e.what());
  }
  if (standardizer.dim() != info.obs_dim + info.act_dim || estimator->dim() != standardizer.dim())
    throw FormatError("corrupt: estimator dimension " + std::to_string(estimator->dim()) +
                      " disagrees with obs + act = " + std::to_string(info.obs_dim + info.act_dim));
  return RewardModel(std::move(standardizer), std::move(estimator), transform, std::move(info));
}

RowMatrix ConcatRows(RowsRef obs, RowsRef act) {
  EVB_THROW_UNLESS(obs.rows() == act.rows(), "obs has " << obs.rows() << " rows but act has " << act.rows()
                                                         << "; they must pair up row by row");
  RowMatrix rows(obs.rows(), obs.cols() + act.cols());
  rows.leftCols(obs.cols()) = obs;
  rows.rightCols(act.cols()) = act;
  return rows;
}

void RequireFinite(RowsRef values, const std::string& name) {
  for (Eigen::Index i = 0; i < values.rows(); ++i)
    for (Eigen::Index j = 0; j < values.cols(); ++j)
      EVB_THROW_UNLESS(std::isfinite(values(i, j)), name << " has a non-finite value " << values(i, j) << " at row "
                                                         << i << ", column " << j);
}

}  // namespace evb

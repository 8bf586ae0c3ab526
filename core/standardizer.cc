#include "core/standardizer.h"

#include <cmath>

#include "core/base/check.h"

namespace evb {

Standardizer Standardizer::Identity(int d) {
  Standardizer s;
  s.mean_ = Vector::Zero(d);
  s.scale_ = Vector::Ones(d);
  s.inv_scale_ = Vector::Ones(d);
  return s;
}

Standardizer Standardizer::Fit(RowsRef rows) {
  EVB_THROW_UNLESS(rows.rows() >= 2, "standardisation needs at least 2 rows, got " << rows.rows());
  Standardizer s;
  s.mean_ = rows.colwise().mean().transpose();
  s.scale_.resize(rows.cols());
  for (Eigen::Index j = 0; j < rows.cols(); ++j) {
    const double var = (rows.col(j).array() - s.mean_[j]).square().mean();
    const double sd = std::sqrt(var);
    s.scale_[j] = sd < kMinScale ? 1.0 : sd;
  }
  s.inv_scale_ = s.scale_.cwiseInverse();
  return s;
}

RowMatrix Standardizer::Apply(RowsRef rows) const {
  EVB_THROW_UNLESS(rows.cols() == dim(), "rows have " << rows.cols() << " columns, expected " << dim());
  RowMatrix z = (rows.rowwise() - mean_.transpose()).array().rowwise() * inv_scale_.transpose().array();
  return z;
}

bool Standardizer::is_identity() const {
  return (mean_.array() == 0.0).all() && (scale_.array() == 1.0).all();
}

void Standardizer::Save(ByteWriter& out) const {
  out.PutVector(mean_);
  out.PutVector(scale_);
}

Standardizer Standardizer::Load(ByteReader& in) {
  Standardizer s;
  s.mean_ = in.GetVector();
  s.scale_ = in.GetVector();
  if (s.mean_.size() != s.scale_.size()) throw FormatError("corrupt: standardiser sizes differ");
  if (!(s.scale_.array() > 0).all() || !s.mean_.allFinite())
    throw FormatError("corrupt: standardiser has a non-positive scale or non-finite mean");
  s.inv_scale_ = s.scale_.cwiseInverse();
  return s;
}

}  // namespace evb

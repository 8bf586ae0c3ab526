#include "core/estimator.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include "core/base/check.h"
#include "core/parallel_blocks.h"

namespace evb {

std::string EstimatorOptions::GetString(const std::string& key, const std::string& fallback) const {
  auto it = values_.find(key);
  if (it == values_.end()) return fallback;
  used_.insert(key);
  return it->second;
}

std::string EstimatorOptions::GetChoice(const std::string& key, const std::string& fallback,
                                        const std::vector<std::string>& allowed) const {
  const std::string v = GetString(key, fallback);
  for (const auto& a : allowed)
    if (a == v) return v;
  std::ostringstream msg;
  msg << "--" << key << " " << v << " is not one of:";
  for (const auto& a : allowed) msg << " " << a;
  throw InputError(msg.str());
}

double EstimatorOptions::GetDouble(const std::string& key, double fallback, double min_value,
                                   double max_value) const {
  auto it = values_.find(key);
  if (it == values_.end()) return fallback;
  used_.insert(key);
  const char* s = it->second.c_str();
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s, &end);
  EVB_THROW_UNLESS(end != s && *end == '\0' && errno == 0 && std::isfinite(v),
                   "--" << key << " expects a number, got '" << it->second << "'");
  EVB_THROW_UNLESS(v >= min_value && v <= max_value,
                   "--" << key << " " << v << " is out of range [" << min_value << ", " << max_value << "]");
  return v;
}

int64_t EstimatorOptions::GetInt(const std::string& key, int64_t fallback, int64_t min_value,
                                 int64_t max_value) const {
  auto it = values_.find(key);
  if (it == values_.end()) return fallback;
  used_.insert(key);
  const char* s = it->second.c_str();
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(s, &end, 10);
  EVB_THROW_UNLESS(end != s && *end == '\0' && errno == 0,
                   "--" << key << " expects an integer, got '" << it->second << "'");
  EVB_THROW_UNLESS(v >= min_value && v <= max_value,
                   "--" << key << " " << v << " is out of range [" << min_value << ", " << max_value << "]");
  return v;
}

bool EstimatorOptions::GetFlag(const std::string& key) const {
  auto it = values_.find(key);
  if (it == values_.end()) return false;
  used_.insert(key);
  EVB_THROW_UNLESS(it->second.empty() || it->second == "1" || it->second == "true",
                   "--" << key << " is a flag and takes no value, got '" << it->second << "'");
  return true;
}

void EstimatorOptions::RejectUnused(const std::string& estimator) const {
  std::ostringstream unknown;
  int count = 0;
  for (const auto& [k, v] : values_) {
    if (used_.count(k) == 0) {
      unknown << (count++ ? ", " : "") << "--" << k;
    }
  }
  EVB_THROW_UNLESS(count == 0, "unknown option" << (count > 1 ? "s " : " ") << unknown.str()
                                                << " for estimator " << estimator
                                                << " (see docs/estimators.md)");
}

static_assert(kScoreBlockRows % kScoreTileRows == 0,
              "a scoring block must be a whole number of Eigen's GEMM register tiles (core/estimator.h)");

void SupportEstimator::Score(RowsRef rows, Eigen::Ref<Vector> omega) const {
  EVB_THROW_UNLESS(dim() > 0, "estimator " << kind() << " is not fitted");
  EVB_THROW_UNLESS(rows.cols() == dim(), "rows have " << rows.cols() << " columns but the " << kind()
                                                      << " model expects " << dim());
  EVB_THROW_UNLESS(omega.size() == rows.rows(),
                   "omega has " << omega.size() << " entries for " << rows.rows() << " rows");
  // blocks in parallel: each block is its own GEMM, writing a disjoint slice of omega. A
  // partial block is padded (with copies of its first row) to a multiple of the tile size, so
  // every row goes through kernels of the same shapes: a row's score is bit-identical whatever
  // rows share its batch (the server coalesces requests freely and reward_client must return
  // exactly what reward_score does)
  const Eigen::Index block = block_rows();
  const Eigen::Index tile = score_tile_rows();
  ForEachBlock(rows.rows(), block, [&](Eigen::Index begin, Eigen::Index len) {
    const Eigen::Index padded_len = std::min(block, (len + tile - 1) / tile * tile);
    if (len == padded_len) {
      ScoreBlock(rows.middleRows(begin, len), omega.segment(begin, len));
      return;
    }
    RowMatrix padded(padded_len, rows.cols());
    padded.topRows(len) = rows.middleRows(begin, len);
    padded.bottomRows(padded_len - len).rowwise() = rows.row(begin);
    Vector padded_omega(padded_len);
    ScoreBlock(padded, padded_omega);
    omega.segment(begin, len) = padded_omega.head(len);
  });
}

static_assert(kScoreTileRowsFloat32 % kScoreTileRows == 0 && kScoreBlockRows % kScoreTileRowsFloat32 == 0,
              "a scoring block must be a whole number of Eigen's float GEMM register tiles");

void SupportEstimator::set_precision(Precision precision) {
  EVB_THROW_UNLESS(precision == Precision::kFloat64 || supports_float32(),
                   "estimator " << kind() << " has no float32 scoring; use --precision float64 (docs/estimators.md)");
  precision_ = precision;
  if (dim() > 0) PreparePrecision();
}

Vector SupportEstimator::Score(RowsRef rows) const {
  Vector omega(rows.rows());
  Score(rows, omega);
  return omega;
}

}  // namespace evb

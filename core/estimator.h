#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "core/base/serialize.h"
#include "core/base/types.h"
#include "core/precision.h"

namespace evb {

/// One described property of a fitted estimator: an integer, a real or a string.
using DescValue = std::variant<int64_t, double, std::string>;
/// Ordered key/value description (printed by reward_fit, sent in the server's status).
using Description = std::vector<std::pair<std::string, DescValue>>;

/// Estimator options given as strings (from the command line or a config), parsed and checked by
/// the estimator that consumes them. Keys are option names without the leading dashes.
class EstimatorOptions {
 public:
  EstimatorOptions() = default;
  EstimatorOptions(std::initializer_list<std::pair<const std::string, std::string>> init) : values_(init) {}

  void Set(const std::string& key, const std::string& value) { values_[key] = value; }
  bool Has(const std::string& key) const { return values_.count(key) > 0; }

  /// Each getter marks the key as consumed and throws InputError naming the option when the
  /// value does not parse or is out of range.
  std::string GetString(const std::string& key, const std::string& fallback) const;
  std::string GetChoice(const std::string& key, const std::string& fallback,
                        const std::vector<std::string>& allowed) const;
  double GetDouble(const std::string& key, double fallback, double min_value, double max_value) const;
  int64_t GetInt(const std::string& key, int64_t fallback, int64_t min_value, int64_t max_value) const;
  bool GetFlag(const std::string& key) const;

  /// Throws InputError listing every option that no getter consumed (unknown for this estimator).
  void RejectUnused(const std::string& estimator) const;

  const std::map<std::string, std::string>& values() const { return values_; }

 private:
  std::map<std::string, std::string> values_;
  mutable std::set<std::string> used_;
};

/// Rows per scoring block. Blocks are scored in kernels of fixed shapes, so a row's score never
/// depends on the rows batched with it: a full block has kScoreBlockRows rows, and a partial one
/// is padded to a multiple of kScoreTileRows. The tile is the register tile height of Eigen's
/// GEMM kernel for doubles in this build (3 packets: 12 rows with AVX2, 24 with AVX-512): rows
/// that fall in a kernel's remainder are summed in another order, which changed the last bits at
/// 256 rows and with a tile of 4 (tests/core/row_independence_test.cc). One tile (not a larger
/// multiple) pads a single row as little as the kernel allows. kScoreBlockRows is a whole number
/// of tiles in every instruction set (checked in core/estimator.cc).
inline constexpr Eigen::Index kScoreBlockRows = 240;
inline constexpr Eigen::Index kScoreTileRows = Eigen::internal::gebp_traits<double, double>::mr;
/// The same for float32 kernels, whose register tile is twice as tall (3 packets of floats: 24
/// rows with AVX2, 48 with AVX-512).
inline constexpr Eigen::Index kScoreTileRowsFloat32 = Eigen::internal::gebp_traits<float, float>::mr;

/// The one interface behind which every support estimator of the paper sits.
///
/// An estimator is fitted once on expert rows and maps any row x to a support score
/// Omega(x) >= 0 (large = far from the expert's support). Rows reach it already standardised by
/// the owning RewardModel unless standardize_input() is false.
///
/// Threading: Fit, Load are not thread-safe. Score and everything const are safe for any number
/// of concurrent callers on a fitted estimator (the server scores on TBB workers).
class SupportEstimator {
 public:
  virtual ~SupportEstimator() = default;

  /// Name used on the command line and in model files ("evb", "ij", "ntk", "kde", "red").
  virtual std::string kind() const = 0;
  /// Fits on rows (N x d). All randomness comes from seed.
  virtual void Fit(const RowMatrix& rows, uint64_t seed) = 0;
  /// Input dimension d once fitted or loaded (0 before).
  virtual int dim() const = 0;
  /// Writes / reads the fitted parameters and every cached scoring structure.
  virtual void Save(ByteWriter& out) const = 0;
  virtual void Load(ByteReader& in) = 0;
  /// Human-readable properties: options, sizes, cache sizes, diagnostics from the fit.
  virtual Description Describe() const = 0;
  /// A new, unfitted estimator with the same options (for cross-fitted calibration).
  virtual std::unique_ptr<SupportEstimator> CloneUnfitted() const = 0;
  /// False for estimators that work on raw rows (the paper-linear sieve variant).
  virtual bool standardize_input() const { return true; }
  /// The reward is exp(-tau * Omega^power); 1 unless the estimator's convention differs.
  virtual double reward_power() const { return 1.0; }
  /// Default tau when neither --tau nor --calibrate is given (0: calibrate).
  virtual double default_tau() const { return 0.0; }

  /// Scores a batch into omega (rows.rows() entries). The batch is split into blocks of
  /// block_rows() scored in parallel on TBB; each block goes through ScoreBlock at full size.
  void Score(RowsRef rows, Eigen::Ref<Vector> omega) const;
  Vector Score(RowsRef rows) const;

  /// Rows per parallel block (a block is one GEMM-sized unit of work; see kScoreBlockRows).
  virtual Eigen::Index block_rows() const { return kScoreBlockRows; }
  /// A partial block is padded to a multiple of this many rows (kScoreTileRows, or
  /// kScoreTileRowsFloat32 in float32: GEMM-based kernels, whose rounding depends on the block's
  /// shape). 1 for kernels that score each row on its own.
  virtual Eigen::Index score_tile_rows() const {
    return precision_ == Precision::kFloat32 ? kScoreTileRowsFloat32 : kScoreTileRows;
  }

  /// The arithmetic Score uses (core/precision.h). float64 until set_precision says otherwise.
  Precision precision() const { return precision_; }
  /// Whether this estimator has float32 kernels (where their accuracy was measured to allow it:
  /// docs/estimators.md "Precision").
  virtual bool supports_float32() const { return false; }
  /// The precision a model of this estimator gets when --precision is not given.
  virtual Precision default_precision() const { return Precision::kFloat64; }
  /// Chooses the scoring arithmetic, before or after Fit / Load (not thread-safe: before
  /// serving). Throws InputError for float32 on an estimator without float32 kernels.
  void set_precision(Precision precision);

 protected:
  /// Scores one block; must be thread-safe (const, no shared scratch).
  virtual void ScoreBlock(RowsRef rows, Eigen::Ref<Vector> omega) const = 0;
  /// Builds (or drops) the caches of the current precision's kernels from the fitted parameters.
  /// Called by set_precision on a fitted estimator; estimators with float32 kernels also call it
  /// at the end of Fit and Load.
  virtual void PreparePrecision() {}

 private:
  Precision precision_ = Precision::kFloat64;
};

}  // namespace evb

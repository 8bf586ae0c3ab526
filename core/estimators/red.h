#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/estimator.h"
#include "core/nn/mlp.h"
#include "core/nn/mlp_float32.h"

namespace evb {

/// Options of the RED baseline; defaults are RED's code release (Wang et al. 2019,
/// rnd_gail/rnd_critic.py and mujoco_main.py) for Hopper, Walker2d and Ant.
struct RedOptions {
  /// Largest width / depth accepted for any of the networks.
  static constexpr int kMaxWidth = 4096;
  static constexpr int kMaxLayers = 16;

  int hidden = 128;           ///< --hidden: predictor width (RED: 128; 20 for HalfCheetah)
  int predictor_layers = 1;   ///< --predictor-layers: predictor hidden layers (RED: 1)
  int target_width = 128;     ///< --target-width: target width (RED: 128; 20 for HalfCheetah)
  int target_layers = 4;      ///< --target-layers: target hidden layers (RED: 4)
  int outputs = 128;          ///< --outputs: output dimension of both networks (RED: 128)
  int ensemble = 1;           ///< --ensemble: K target/predictor pairs (RED: 1)
  int epochs = 200;           ///< --epochs: passes over the expert rows (RED: 200)
  int batch = 32;             ///< --batch: minibatch rows (RED: 32, last partial batch kept)
  double lr = 1e-3;           ///< --lr: Adam learning rate (RED: 1e-3, TF Adam defaults)
  bool raw = false;           ///< --raw: score raw rows like RED's release (default: standardised)

  /// Parses the options above from EstimatorOptions (InputError naming the option when a value
  /// is malformed or out of range).
  static RedOptions Parse(const EstimatorOptions& options);
};

/// RED, the baseline (paper 2.1, eqs. 2-4): K frozen random target networks f_k and K
/// predictors f_hat_k trained by Adam on the expert rows to match them (eq. 2);
/// Omega(x) = (1/K) sum_k mean over outputs of (f_hat_k(x) - f_k(x))^2 (eq. 3), large off the
/// expert's support. The reward exp(-tau Omega) is eq. 4 with sigma1 = tau.
///
/// Networks as in RED's release: leaky ReLU (slope 0.2, TF's default) hidden layers, a linear
/// output layer, Glorot-uniform weights and zero biases; inputs concat(s, a). The loss is the
/// mean over the minibatch and outputs of the squared error; each epoch reshuffles (seeded
/// std::mt19937_64) and keeps the final partial batch. Targets are evaluated once on the rows.
///
/// Differences from the release: rows arrive standardised by the owning model unless --raw
/// (the release fed raw observations and actions); double precision (the release used float32;
/// --precision float32 scores in float32 here too, training stays float64).
///
/// Threading: Fit and Load are not thread-safe; Score and every const method are.
class Red : public SupportEstimator {
 public:
  /// Leaky ReLU slope of the hidden layers (tf.nn.leaky_relu's default alpha).
  static constexpr double kLeakySlope = 0.2;

  /// An unfitted estimator; throws InputError naming the first out-of-range option.
  explicit Red(const RedOptions& options = {});

  /// "red".
  std::string kind() const override { return "red"; }
  /// Initialises the K networks from seed, precomputes the target outputs on the rows and trains
  /// the predictors. Throws InputError for an empty or non-finite input.
  void Fit(const RowMatrix& rows, uint64_t seed) override;
  /// Input dimension once fitted or loaded (0 before).
  int dim() const override { return dim_; }
  /// Writes options, seed, fit diagnostics and all 2K networks (throws if unfitted).
  void Save(ByteWriter& out) const override;
  /// Throws FormatError for truncated, corrupted or inconsistent bytes; *this is unchanged then.
  void Load(ByteReader& in) override;
  /// Options, architecture, and the fit's in-sample mean Omega before and after training,
  /// last-epoch loss and fit seconds.
  Description Describe() const override;
  /// A new unfitted Red with the same options.
  std::unique_ptr<SupportEstimator> CloneUnfitted() const override;
  /// True unless --raw (RED's release fed raw rows).
  bool standardize_input() const override { return !options_.raw; }
  /// 0: calibrate; RED's own fixed sigma1 (250000 Hopper/Walker2d/Ant, 25000 HalfCheetah with
  /// width 20, 2500 Humanoid) is given with --tau.
  double default_tau() const override { return 0.0; }
  /// float32 scoring: the networks' forward passes in row-stable float32 kernels
  /// (nn::MlpFloat32), training stays float64.
  bool supports_float32() const override { return true; }
  /// float32 by default: on the three bundled environments it leaves the AUC unchanged to 4
  /// decimals and the reward within 1.1e-5 (docs/estimators.md "Precision").
  Precision default_precision() const override { return Precision::kFloat32; }
  /// float32 pads nothing: its kernels are row-stable.
  Eigen::Index score_tile_rows() const override {
    return precision() == Precision::kFloat32 ? 1 : SupportEstimator::score_tile_rows();
  }

  /// The options in use (restored by Load).
  const RedOptions& options() const { return options_; }
  /// The frozen targets and trained predictors, one of each per ensemble member.
  const std::vector<nn::Mlp>& targets() const { return targets_; }
  const std::vector<nn::Mlp>& predictors() const { return predictors_; }
  /// Mean in-sample Omega right after initialisation and after training (fit diagnostics).
  double initial_in_sample_omega() const { return initial_omega_; }
  double final_in_sample_omega() const { return final_omega_; }

 protected:
  void ScoreBlock(RowsRef rows, Eigen::Ref<Vector> omega) const override;
  void PreparePrecision() override;

 private:
  void ScoreBlockFloat32(RowsRef rows, Eigen::Ref<Vector> omega) const;
  /// Trains predictor k on rows against the precomputed target outputs; returns the mean
  /// training loss of the last epoch.
  double TrainPredictor(int k, const RowMatrix& rows, const RowMatrix& target_out, uint64_t seed);

  RedOptions options_;
  int dim_ = 0;
  uint64_t seed_ = 0;
  int64_t fit_rows_ = 0;
  double initial_omega_ = 0.0;
  double final_omega_ = 0.0;
  double final_loss_ = 0.0;
  double fit_seconds_ = 0.0;
  std::vector<nn::Mlp> targets_;
  std::vector<nn::Mlp> predictors_;
  std::vector<nn::MlpFloat32> targets_f_, predictors_f_;  // in float32: their rounded copies
};

}  // namespace evb

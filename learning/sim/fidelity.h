#pragma once

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "core/base/types.h"
#include "learning/sim/model.h"

namespace evb::sim {

/// One-step fidelity of an environment model against recorded expert rows (Gym v2 layout, rows in
/// time order, trajectories of traj_len rows). Row t (not the last of its trajectory, no clipped
/// velocity) gives the full state but x (data/README.md); the environment is set to it, stepped
/// once with action t, and its observation compared with row t + 1. Errors are |predicted -
/// recorded| divided by the expert's per-dimension standard deviation over all rows.
struct FidelityReport {
  std::string env;
  int rows = 0;
  int trajectories = 0;
  int replayed = 0;                  ///< rows compared with their successor
  int skipped_end = 0;               ///< last rows of trajectories (no successor)
  int skipped_clipped = 0;           ///< other rows with a clipped velocity (|v| >= 10, Hopper / Walker2d)
  int unhealthy = 0;                 ///< replayed steps after which this environment would terminate
  std::vector<std::string> dims;     ///< observation entry names
  Eigen::VectorXd expert_std;        ///< per dimension (population std over all rows)
  Eigen::VectorXd median, p90, max;  ///< per dimension, in expert std units
  double pooled_median = 0, pooled_p90 = 0, pooled_max = 0;  ///< over all dimensions and rows
  double pooled_mean = 0;
  int worst_dim = 0;  ///< the dimension with the largest median
  /// True return per trajectory under this environment's reward: the sum over rows of the reward
  /// of the one-step replay from that row (last rows included). For rows with a clipped velocity
  /// (no replay possible) the forward term is estimated from the recorded forward velocity
  /// (trapezoid of rows t and t + 1) and the control and healthy terms are exact.
  std::vector<double> returns;
  std::vector<int> estimated_rows;  ///< per trajectory, rows whose forward term was estimated
  /// The same sum with every row's forward term taken from the recorded velocities (the
  /// estimate data/README.md quotes).
  std::vector<double> returns_from_velocity;
  double seconds = 0;  ///< wall time of the replay
};

/// Replays the rows as described above. Throws evb::InputError for an unknown environment, for
/// arrays of the wrong width or length, or a length that is not whole trajectories, and
/// std::runtime_error if a replay raises a MuJoCo warning. `model` replaces the bundled model
/// (an edited model file, to see what the check detects).
FidelityReport MeasureFidelity(const std::string& env, const RowMatrix& obs, const RowMatrix& act,
                               int traj_len, ModelPtr model = nullptr);

/// Linear-interpolation quantile (numpy's default) of values, q in [0, 1]; values is reordered.
double Quantile(std::vector<double>& values, double q);

/// Environment steps per second with uniform random actions in [-1, 1], resetting when an episode
/// ends: `threads` threads, each with its own environment on the shared model, `steps` steps each.
struct BenchResult {
  std::string env;
  int threads = 1;
  long long steps = 0;     ///< total over threads
  long long episodes = 0;  ///< completed episodes, total
  double seconds = 0;
  double steps_per_second = 0;  ///< total over threads
};
BenchResult BenchEnvironment(const std::string& env, long long steps_per_thread, int threads, uint64_t seed);

}  // namespace evb::sim

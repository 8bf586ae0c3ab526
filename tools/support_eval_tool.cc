// support_eval: cross-validated separation of held-out expert rows from off-support rows.
#include <iomanip>
#include <memory>

#include "core/base/check.h"
#include "core/registry.h"
#include "core/separation.h"
#include "core/io/npy.h"
#include "tools/commands.h"
#include "tools/fit_flags.h"

namespace evb::tools {

namespace {
constexpr const char* kAbout =
    "support_eval: fits on all trajectories but one, scores the held-out one against the same states with its\n"
    "actions shuffled and with uniform random actions, and reports the AUC of the reward, the fit\n"
    "time and the scoring throughput. --folds K holds out the last K trajectories in turn.";
}  // namespace

int RunSupportEval(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  CLI::App app(kAbout, "support_eval");
  SeparationConfig config;
  std::string obs_path, act_path, folds = "all", label;
  bool json = false;
  long long threads = 0;
  app.add_option("--estimator", config.estimator, "one of evb, ij, ntk, kde, red")->required();
  app.add_option("--obs", obs_path, "expert observations .npy")->required();
  app.add_option("--act", act_path, "expert actions .npy")->required();
  app.add_option("--traj-len", config.traj_len, "rows per expert trajectory")->required();
  app.add_option("--seed", config.seed, "seeds the fits and the shuffles")->capture_default_str();
  app.add_option("--folds", folds, "all, or K: hold out the last K trajectories in turn")->capture_default_str();
  app.add_option("--throughput-rows", config.throughput_rows, "rows scored for the throughput")
      ->capture_default_str();
  cli::AddThreadsOption(app, &threads);
  app.add_flag("--json", json, "print the result as one JSON line");
  app.add_option("--label", label, "a label carried into the JSON line");
  AllowEstimatorOptions(app);
  return cli::RunTool(app, argc, argv, out, err, [&] {
    EVB_THROW_UNLESS(config.traj_len > 0, "non-positive --traj-len " << config.traj_len);
    const auto thread_limit = cli::LimitThreads(threads);
    config.options = EstimatorOptionsOf(app);
    MakeEstimator(config.estimator, config.options);

    const RowMatrix obs = ReadNpy(obs_path);
    const RowMatrix act = ReadNpy(act_path);
    EVB_THROW_UNLESS(obs.rows() % config.traj_len == 0, obs_path << ": " << obs.rows()
                                                                 << " rows are not whole trajectories of "
                                                                 << config.traj_len);
    const int n_traj = static_cast<int>(obs.rows() / config.traj_len);
    if (folds != "all") {
      char* end = nullptr;
      const long k = std::strtol(folds.c_str(), &end, 10);
      EVB_THROW_UNLESS(*end == '\0' && k >= 1 && k <= n_traj,
                       "--folds must be 'all' or 1.." << n_traj << ", got " << folds);
      for (int i = n_traj - static_cast<int>(k); i < n_traj; ++i) config.held_out.push_back(i);
    }
    const SeparationResult r = MeasureSeparation(obs, act, config, [&](const std::string& line) {
      if (!json) err << "support_eval: " << line << std::endl;
    });
    if (json) {
      cli::Json j;
      j["label"] = label;
      j["estimator"] = config.estimator;
      j["obs"] = obs_path;
      j["auc_shuffled"] = r.auc_shuffled;
      j["auc_random"] = r.auc_random;
      j["fold_auc_shuffled"] = r.fold_auc_shuffled;
      j["fold_auc_random"] = r.fold_auc_random;
      j["fit_seconds"] = r.fit_seconds;
      j["fit_rows"] = r.fit_rows;
      j["score_rows_per_second"] = r.score_rows_per_second;
      j["options"] = cli::Json(config.options.values());
      j["precision"] = PrecisionName(r.precision);
      if (r.precision == Precision::kFloat32) {
        const PrecisionCheck& c = r.float64_check;
        j["float64_auc_shuffled"] = c.auc_shuffled;
        j["float64_auc_random"] = c.auc_random;
        j["max_omega_rel_error"] = c.max_omega_rel_error;
        j["max_reward_rel_error"] = c.max_reward_rel_error;
        j["p99_reward_rel_error"] = c.p99_reward_rel_error;
        j["reward_rows_compared"] = c.rows_compared;
        j["rows_scored"] = c.rows_scored;
      }
      out << cli::JsonLine(j) << "\n";
    } else {
      out << std::setprecision(4) << "AUC shuffled actions " << r.auc_shuffled << ", random actions "
          << r.auc_random << "; fit " << r.fit_seconds << " s on " << r.fit_rows << " rows; score "
          << r.score_rows_per_second << " rows/s (" << PrecisionName(r.precision) << ")\n";
      if (r.precision == Precision::kFloat32) {
        const PrecisionCheck& c = r.float64_check;
        out << "float64 of the same fits: AUC shuffled " << c.auc_shuffled << ", random " << c.auc_random
            << "; float32 against it: Omega relative error max " << c.max_omega_rel_error
            << ", reward relative error max " << c.max_reward_rel_error << ", p99 " << c.p99_reward_rel_error
            << " (over the " << c.rows_compared << " of " << c.rows_scored << " rows whose reward is >= "
            << PrecisionCheck::kRewardFloor << ")\n";
      }
    }
    return 0;
  });
}

}  // namespace evb::tools

// reward_fit: fit a support model on expert demonstrations and write a model file.
#include <chrono>
#include <iomanip>
#include <memory>
#include <sstream>

#include "core/base/check.h"
#include "core/fit.h"
#include "core/registry.h"
#include "core/model_file.h"
#include "core/io/npy.h"
#include "tools/commands.h"
#include "tools/fit_flags.h"

namespace evb::tools {

namespace {
constexpr const char* kAbout =
    "reward_fit: fits a support estimator on expert demonstrations (rows of whole trajectories of\n"
    "--traj-len rows), chooses tau (fixed, calibrated, or the estimator's default rule) and writes\n"
    "the model file reward_score and reward_server read.";

std::string Quantiles(const std::vector<double>& q) {
  if (q.empty()) return "-";
  std::ostringstream s;
  s << std::setprecision(4) << q[0] << " / " << q[1] << " / " << q[2];
  return s.str();
}
}  // namespace

int RunRewardFit(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  CLI::App app(kAbout, "reward_fit");
  FitConfig config;
  std::string obs_path, act_path, out_path;
  bool json = false, quiet = false;
  long long threads = 0;
  app.add_option("--estimator", config.estimator, "one of evb, ij, ntk, kde, red")->required();
  app.add_option("--obs", obs_path, "expert observations .npy")->required();
  app.add_option("--act", act_path, "expert actions .npy")->required();
  app.add_option("--traj-len", config.traj_len, "rows per expert trajectory, e.g. 1000")->required();
  app.add_option("--out", out_path, "where to write the model file")->required();
  app.add_option("--seed", config.seed, "seeds the estimator and the calibration folds")->capture_default_str();
  AddTauOptions(app, &config);
  cli::AddThreadsOption(app, &threads);
  app.add_flag("--json", json, "print the summary as one JSON line");
  app.add_flag("--quiet", quiet, "no progress lines on stderr");
  AllowEstimatorOptions(app);
  return cli::RunTool(app, argc, argv, out, err, [&] {
    EVB_THROW_UNLESS(config.traj_len > 0,
                     "non-positive --traj-len " << config.traj_len << " (rows per expert trajectory, e.g. 1000)");
    const auto thread_limit = cli::LimitThreads(threads);
    config.options = EstimatorOptionsOf(app);
    // unknown estimator or options fail here, before the data is read
    MakeEstimator(config.estimator, config.options);

    const RowMatrix obs = ReadNpy(obs_path);
    const RowMatrix act = ReadNpy(act_path);
    const auto start = std::chrono::steady_clock::now();
    const RewardModel model = FitRewardModel(obs, act, config, [&](const std::string& line) {
      if (!quiet) err << "reward_fit: " << line << std::endl;
    });
    const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    SaveModel(out_path, model);

    const ModelInfo& info = model.info();
    const Description description = model.estimator().Describe();
    if (json) {
      cli::Json j;
      j["estimator"] = model.estimator().kind();
      j["precision"] = PrecisionName(model.precision());
      j["rows"] = info.fit_rows;
      j["dims"] = model.dim();
      j["obs_dim"] = info.obs_dim;
      j["act_dim"] = info.act_dim;
      j["trajectories"] = info.fit_rows / info.traj_len;
      j["seed"] = info.seed;
      j["fit_seconds"] = info.fit_seconds;
      j["total_seconds"] = total;
      j["tau"] = model.transform().tau;
      j["reward_power"] = model.transform().power;
      j["tau_rule"] = info.tau_rule;
      j["held_out_reward_quantiles_10_50_90"] = info.held_out_reward_quantiles;
      j["in_sample_reward_quantiles_10_50_90"] = info.in_sample_reward_quantiles;
      j["parameters"] = DescriptionJson(description);
      j["model"] = out_path;
      out << cli::JsonLine(j) << "\n";
    } else {
      out << "estimator   " << model.estimator().kind() << " (" << FormatDescription(description) << ")\n"
          << "rows        " << info.fit_rows << " x " << model.dim() << " (obs " << info.obs_dim << " + act "
          << info.act_dim << "), " << info.fit_rows / info.traj_len << " trajectories of " << info.traj_len
          << "\n"
          << "precision   " << PrecisionName(model.precision()) << " scoring\n"
          << "fit time    " << std::setprecision(3) << info.fit_seconds << " s (total with calibration "
          << total << " s)\n"
          << "tau         " << std::setprecision(6) << model.transform().tau << " (" << info.tau_rule;
      if (info.tau_rule == "calibrated")
        out << ": held-out expert Omega quantile " << info.calibration_q << " gets reward "
            << info.calibration_r;
      out << "; reward = exp(-tau * Omega" << (model.transform().power != 1.0 ? "^2" : "") << "))\n"
          << "expert reward quantiles q10 / q50 / q90: held-out " << Quantiles(info.held_out_reward_quantiles)
          << "; in-sample " << Quantiles(info.in_sample_reward_quantiles) << "\n"
          << "wrote       " << out_path << "\n";
    }
    return 0;
  });
}

}  // namespace evb::tools

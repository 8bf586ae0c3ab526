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
#include "tools/cli/args.h"
#include "tools/commands.h"

namespace evb::tools {

namespace {
constexpr const char* kUsage =
    "usage: reward_fit --estimator {evb,ij,ntk,kde,red} --obs O.npy --act A.npy --traj-len T --out MODEL\n"
    "                  [--seed S] [--tau X | --calibrate] [--calibration-q Q] [--calibration-r R]\n"
    "                  [--threads N] [--json] [--quiet] [estimator options]\n"
    "estimator options (defaults in docs/estimators.md):\n"
    "  evb: --basis {linear,poly2,rff,relu,paper-linear} --features L --lambda X --lengthscale L --alpha A\n"
    "  ij:  --trees B --min-leaf M --max-features F --max-depth D\n"
    "  ntk: --depth D --lambda X --inducing M --bias B\n"
    "  kde: --pca K --pca-variance F --whiten --bandwidth {H,scott,silverman,cv} --kde-method M --tol T\n"
    "  red: --hidden H --target-width W --target-layers L --outputs O --ensemble K --epochs E --batch B --lr "
    "X\n";

std::string Quantiles(const std::vector<double>& q) {
  if (q.empty()) return "-";
  std::ostringstream s;
  s << std::setprecision(4) << q[0] << " / " << q[1] << " / " << q[2];
  return s.str();
}
}  // namespace

int RunRewardFit(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  return RunTool("reward_fit", kUsage, argc, argv, out, err, [&](Args& args) {
    FitConfig config;
    config.estimator = args.TakeRequired("estimator", "one of evb, ij, ntk, kde, red");
    const std::string obs_path = args.TakeRequired("obs", "expert observations .npy");
    const std::string act_path = args.TakeRequired("act", "expert actions .npy");
    config.traj_len = static_cast<int>(args.TakeInt("traj-len", 0));
    EVB_THROW_UNLESS(config.traj_len > 0,
                     "missing or non-positive --traj-len (rows per expert trajectory, e.g. 1000)");
    const std::string out_path = args.TakeRequired("out", "where to write the model file");
    config.seed = static_cast<uint64_t>(args.TakeInt("seed", 0));
    const bool calibrate = args.TakeFlag("calibrate");
    const bool fixed = args.Has("tau");
    EVB_THROW_UNLESS(!(calibrate && fixed), "--tau and --calibrate exclude each other");
    if (fixed) {
      config.tau_rule = TauRule::kFixed;
      config.tau = args.TakeDouble("tau", 0.0);
      EVB_THROW_UNLESS(config.tau > 0, "--tau must be positive, got " << config.tau);
    } else if (calibrate) {
      config.tau_rule = TauRule::kCalibrate;
    }
    config.calibration_q = args.TakeDouble("calibration-q", config.calibration_q);
    config.calibration_r = args.TakeDouble("calibration-r", config.calibration_r);
    const bool json = args.TakeFlag("json");
    const bool quiet = args.TakeFlag("quiet");
    const auto thread_limit = args.TakeThreadLimit();
    config.options = args.TakeRestAsEstimatorOptions();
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
      JsonObject j;
      j.Add("estimator", model.estimator().kind())
          .Add("rows", static_cast<long long>(info.fit_rows))
          .Add("dims", model.dim())
          .Add("obs_dim", info.obs_dim)
          .Add("act_dim", info.act_dim)
          .Add("trajectories", static_cast<long long>(info.fit_rows / info.traj_len))
          .Add("seed", static_cast<long long>(info.seed))
          .Add("fit_seconds", info.fit_seconds)
          .Add("total_seconds", total)
          .Add("tau", model.transform().tau)
          .Add("reward_power", model.transform().power)
          .Add("tau_rule", info.tau_rule)
          .Add("held_out_reward_quantiles_10_50_90", info.held_out_reward_quantiles)
          .Add("in_sample_reward_quantiles_10_50_90", info.in_sample_reward_quantiles)
          .Add("parameters", description)
          .Add("model", out_path);
      out << j.str() << "\n";
    } else {
      out << "estimator   " << model.estimator().kind() << " (" << FormatDescription(description) << ")\n"
          << "rows        " << info.fit_rows << " x " << model.dim() << " (obs " << info.obs_dim << " + act "
          << info.act_dim << "), " << info.fit_rows / info.traj_len << " trajectories of " << info.traj_len
          << "\n"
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

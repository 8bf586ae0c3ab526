// support_eval: cross-validated separation of held-out expert rows from off-support rows.
#include <iomanip>
#include <memory>

#include "core/base/check.h"
#include "core/registry.h"
#include "core/separation.h"
#include "core/io/npy.h"
#include "tools/cli/args.h"
#include "tools/commands.h"

namespace evb::tools {

namespace {
constexpr const char* kUsage =
    "usage: support_eval --estimator KIND --obs O.npy --act A.npy --traj-len T [--seed S]\n"
    "                    [--folds all|K] [--throughput-rows N] [--threads N] [--json] [estimator options]\n"
    "Fits on all trajectories but one, scores the held-out one against the same states with its\n"
    "actions shuffled and with uniform random actions, and reports the AUC of the reward, the fit\n"
    "time and the scoring throughput. --folds K holds out the last K trajectories in turn.\n";
}  // namespace

int RunSupportEval(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  return RunTool("support_eval", kUsage, argc, argv, out, err, [&](Args& args) {
    SeparationConfig config;
    config.estimator = args.TakeRequired("estimator", "one of evb, ij, ntk, kde, red");
    const std::string obs_path = args.TakeRequired("obs", "expert observations .npy");
    const std::string act_path = args.TakeRequired("act", "expert actions .npy");
    config.traj_len = static_cast<int>(args.TakeInt("traj-len", 0));
    EVB_THROW_UNLESS(config.traj_len > 0, "missing or non-positive --traj-len");
    config.seed = static_cast<uint64_t>(args.TakeInt("seed", 0));
    const std::string folds = args.TakeString("folds", "all");
    config.throughput_rows = static_cast<int>(args.TakeInt("throughput-rows", config.throughput_rows));
    const auto thread_limit = args.TakeThreadLimit();
    const bool json = args.TakeFlag("json");
    const std::string label = args.TakeString("label", "");
    config.options = args.TakeRestAsEstimatorOptions();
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
      JsonObject j;
      j.Add("label", label)
          .Add("estimator", config.estimator)
          .Add("obs", obs_path)
          .Add("auc_shuffled", r.auc_shuffled)
          .Add("auc_random", r.auc_random)
          .Add("fold_auc_shuffled", r.fold_auc_shuffled)
          .Add("fold_auc_random", r.fold_auc_random)
          .Add("fit_seconds", r.fit_seconds)
          .Add("fit_rows", static_cast<long long>(r.fit_rows))
          .Add("score_rows_per_second", r.score_rows_per_second);
      JsonObject opts;
      for (const auto& [k, v] : config.options.values()) opts.Add(k, v);
      j.AddRaw("options", opts.str());
      out << j.str() << "\n";
    } else {
      out << std::setprecision(4) << "AUC shuffled actions " << r.auc_shuffled << ", random actions "
          << r.auc_random << "; fit " << r.fit_seconds << " s on " << r.fit_rows << " rows; score "
          << r.score_rows_per_second << " rows/s\n";
    }
    return 0;
  });
}

}  // namespace evb::tools

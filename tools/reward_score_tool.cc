// reward_score: score state-action rows with a model file; writes (rows, 2) = [Omega, reward].
#include <chrono>
#include <iomanip>

#include "core/base/check.h"
#include "core/model.h"
#include "core/model_file.h"
#include "core/io/npy.h"
#include "tools/cli/flags.h"
#include "tools/commands.h"

namespace evb::tools {

namespace {
constexpr const char* kAbout =
    "reward_score: scores state-action rows with a model file from reward_fit; writes a float64\n"
    "array (rows, 2): column 0 Omega (support score), column 1 the reward.";
}  // namespace

int RunRewardScore(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  CLI::App app(kAbout, "reward_score");
  std::string model_path, obs_path, act_path, out_path;
  bool quiet = false;
  app.add_option("--model", model_path, "a model file from reward_fit")->required();
  app.add_option("--obs", obs_path, "observations .npy")->required();
  app.add_option("--act", act_path, "actions .npy")->required();
  app.add_option("--out", out_path, "where to write the (rows, 2) .npy")->required();
  app.add_flag("--quiet", quiet, "no summary line on stderr");
  return cli::RunTool(app, argc, argv, out, err, [&] {

    const RewardModel model = LoadModel(model_path);
    const RowMatrix obs = ReadNpy(obs_path);
    const RowMatrix act = ReadNpy(act_path);
    EVB_THROW_UNLESS(obs.cols() == model.info().obs_dim, obs_path << ": observations have " << obs.cols()
                                                                  << " columns but the model expects obs_dim "
                                                                  << model.info().obs_dim);
    EVB_THROW_UNLESS(act.cols() == model.info().act_dim, act_path << ": actions have " << act.cols()
                                                                  << " columns but the model expects act_dim "
                                                                  << model.info().act_dim);
    RequireFinite(obs, obs_path);
    RequireFinite(act, act_path);
    const RowMatrix rows = ConcatRows(obs, act);
    const auto start = std::chrono::steady_clock::now();
    Vector omega, reward;
    model.Score(rows, &omega, &reward);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    RowMatrix result(rows.rows(), 2);
    result.col(0) = omega;
    result.col(1) = reward;
    WriteNpy(out_path, result);
    if (!quiet) {
      err << "reward_score: " << rows.rows() << " rows scored by " << model.estimator().kind() << " in "
          << std::setprecision(3) << seconds * 1e3 << " ms (" << std::setprecision(4)
          << (seconds > 0 ? rows.rows() / seconds : 0.0) << " rows/s); mean reward "
          << (rows.rows() > 0 ? reward.mean() : 0.0) << "; wrote " << out_path << "\n";
    }
    return 0;
  });
}

}  // namespace evb::tools

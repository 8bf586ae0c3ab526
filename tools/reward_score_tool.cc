// reward_score: score state-action rows with a model file; writes (rows, 2) = [Omega, reward].
#include <chrono>
#include <iomanip>

#include "core/base/check.h"
#include "core/model.h"
#include "core/model_file.h"
#include "core/io/npy.h"
#include "tools/cli/args.h"
#include "tools/commands.h"

namespace evb::tools {

namespace {
constexpr const char* kUsage =
    "usage: reward_score --model MODEL --obs O.npy --act A.npy --out R.npy [--quiet]\n"
    "writes a float64 array (rows, 2): column 0 Omega (support score), column 1 the reward\n";
}  // namespace

int RunRewardScore(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  return RunTool("reward_score", kUsage, argc, argv, out, err, [&](Args& args) {
    const std::string model_path = args.TakeRequired("model", "a model file from reward_fit");
    const std::string obs_path = args.TakeRequired("obs", "observations .npy");
    const std::string act_path = args.TakeRequired("act", "actions .npy");
    const std::string out_path = args.TakeRequired("out", "where to write the (rows, 2) .npy");
    const bool quiet = args.TakeFlag("quiet");
    args.RejectRest("reward_score");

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

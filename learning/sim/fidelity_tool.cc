// sim_fidelity: one-step fidelity of the MuJoCo models against the bundled expert rows, the
// demonstrations' true return under the project's reward, and (--bench) env steps per second.
#include "learning/sim/fidelity_tool.h"

#include <cstdio>
#include <iomanip>
#include <sstream>

#include "core/base/check.h"
#include "core/io/npy.h"
#include "learning/sim/fidelity.h"
#include "learning/sim/model.h"
#include "tools/cli/args.h"

namespace evb::sim {

namespace {

constexpr const char* kUsage =
    "usage: sim_fidelity --env Hopper|Walker2d|HalfCheetah [--data DIR | --obs O.npy --act A.npy]\n"
    "                    [--traj-len 1000] [--model EDITED.xml] [--json | --markdown] [--label L]\n"
    "       sim_fidelity --env NAME --bench STEPS [--threads N] [--seed S] [--json | --markdown]\n"
    "Replays every usable expert row one environment step (from the recorded state, with the\n"
    "recorded action) and reports the error against the next row per observation dimension in\n"
    "units of the expert's std (median, p90, max), and the true return of each trajectory under\n"
    "the environment's reward. --data DIR reads DIR/ENV-v2.observations.npy and .actions.npy\n"
    "(default DIR: data). --model replays with an edited model file instead of the bundled one.\n"
    "--bench measures env steps per second with uniform random actions in\n"
    "[-1, 1] (reset when an episode ends), N threads each with its own environment (default 1).\n";

std::string Fmt(double v, int precision = 3) {
  std::ostringstream s;
  s << std::setprecision(precision) << v;
  return s.str();
}

std::string FmtFixed(double v, int decimals) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(decimals) << v;
  return s.str();
}

std::vector<double> ToStd(const Eigen::VectorXd& v) {
  return std::vector<double>(v.data(), v.data() + v.size());
}

std::string JsonStrings(const std::vector<std::string>& v) {
  std::string s = "[";
  for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + tools::JsonQuote(v[i]);
  return s + "]";
}

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

std::string JoinFixed(const std::vector<double>& v, int decimals) {
  std::string s;
  for (double x : v) s += (s.empty() ? "" : ", ") + FmtFixed(x, decimals);
  return s;
}

int RunBench(tools::Args& args, const std::string& env, std::ostream& out) {
  const long long steps = args.TakeInt("bench", 0);
  EVB_THROW_UNLESS(steps > 0, "--bench needs a positive number of steps per thread");
  const int threads = static_cast<int>(args.TakeInt("threads", 1));
  EVB_THROW_UNLESS(threads >= 1, "--threads must be at least 1");
  const uint64_t seed = static_cast<uint64_t>(args.TakeInt("seed", 0));
  const bool json = args.TakeFlag("json");
  const bool markdown = args.TakeFlag("markdown");
  args.RejectRest("sim_fidelity");
  const BenchResult b = BenchEnvironment(env, steps, threads, seed);
  if (json) {
    tools::JsonObject j;
    j.Add("env", b.env)
        .Add("threads", b.threads)
        .Add("steps", b.steps)
        .Add("episodes", b.episodes)
        .Add("seconds", b.seconds)
        .Add("steps_per_second", b.steps_per_second);
    out << j.str() << "\n";
  } else if (markdown) {
    out << "| " << b.env << " | " << b.threads << " | " << b.steps << " | " << b.episodes << " | "
        << FmtFixed(b.seconds, 2) << " | " << FmtFixed(b.steps_per_second, 0) << " |\n";
  } else {
    out << b.env << ": " << b.steps << " steps (" << b.episodes << " episodes) on " << b.threads
        << " thread(s) in " << FmtFixed(b.seconds, 2) << " s: " << FmtFixed(b.steps_per_second, 0)
        << " env steps/s\n";
  }
  return 0;
}

}  // namespace

int RunSimFidelity(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  try {
    tools::Args args(argc, argv);
    if (args.TakeFlag("help")) {
      out << kUsage;
      return 0;
    }
    const std::string env = args.TakeRequired("env", "Hopper, Walker2d or HalfCheetah");
    ModelFileName(env);  // an unknown name fails here, naming the valid ones
    if (args.Has("bench")) return RunBench(args, env, out);
    const std::string dir = args.TakeString("data", "data");
    const std::string obs_path = args.TakeString("obs", dir + "/" + env + "-v2.observations.npy");
    const std::string act_path = args.TakeString("act", dir + "/" + env + "-v2.actions.npy");
    const int traj_len = static_cast<int>(args.TakeInt("traj-len", 1000));
    const std::string model_path = args.TakeString("model", "");
    const bool json = args.TakeFlag("json");
    const bool markdown = args.TakeFlag("markdown");
    const std::string label = args.TakeString("label", env);
    args.RejectRest("sim_fidelity");
    EVB_THROW_UNLESS(!(json && markdown), "--json and --markdown exclude each other");

    const RowMatrix obs = ReadNpy(obs_path);
    const RowMatrix act = ReadNpy(act_path);
    const FidelityReport r =
        MeasureFidelity(env, obs, act, traj_len, model_path.empty() ? nullptr : LoadModelFile(model_path));
    const double mean_return = Mean(r.returns);
    int estimated = 0;
    for (int e : r.estimated_rows) estimated += e;

    if (json) {
      tools::JsonObject j;
      j.Add("label", label)
          .Add("env", r.env)
          .Add("obs", obs_path)
          .Add("model", model_path.empty() ? "bundled" : model_path)
          .Add("rows", r.rows)
          .Add("trajectories", r.trajectories)
          .Add("replayed", r.replayed)
          .Add("skipped_end", r.skipped_end)
          .Add("skipped_clipped", r.skipped_clipped)
          .Add("unhealthy", r.unhealthy)
          .Add("pooled_median", r.pooled_median)
          .Add("pooled_p90", r.pooled_p90)
          .Add("pooled_max", r.pooled_max)
          .Add("pooled_mean", r.pooled_mean)
          .Add("worst_dim", r.worst_dim)
          .AddRaw("dims", JsonStrings(r.dims))
          .Add("median", ToStd(r.median))
          .Add("p90", ToStd(r.p90))
          .Add("max", ToStd(r.max))
          .Add("expert_std", ToStd(r.expert_std))
          .Add("returns", r.returns)
          .Add("mean_return", mean_return)
          .Add("estimated_rows", static_cast<long long>(estimated))
          .Add("returns_from_velocity", r.returns_from_velocity)
          .Add("seconds", r.seconds);
      out << j.str() << "\n";
    } else if (markdown) {
      // one summary row: env | replayed (skipped) | median / p90 / max | worst dim median |
      // unhealthy | returns | mean | velocity estimate
      out << "| " << r.env << " | " << r.replayed << " (" << r.skipped_end << " ends, " << r.skipped_clipped
          << " clipped) | " << Fmt(r.pooled_median) << " / " << Fmt(r.pooled_p90) << " / "
          << Fmt(r.pooled_max) << " | " << Fmt(r.median[r.worst_dim]) << " (dim " << r.worst_dim << ") | "
          << r.unhealthy << " | " << JoinFixed(r.returns, 1) << " | " << FmtFixed(mean_return, 1) << " | "
          << FmtFixed(Mean(r.returns_from_velocity), 1) << " |\n";
    } else {
      out << r.env << ": " << r.rows << " rows in " << r.trajectories << " trajectories; replayed "
          << r.replayed << " (skipped " << r.skipped_end << " trajectory ends, " << r.skipped_clipped
          << " rows with a clipped velocity) in " << FmtFixed(r.seconds, 2) << " s\n";
      out << "one-step error in expert std units, all dimensions: median " << Fmt(r.pooled_median) << ", p90 "
          << Fmt(r.pooled_p90) << ", max " << Fmt(r.pooled_max) << ", mean " << Fmt(r.pooled_mean)
          << "; steps our health check ends: " << r.unhealthy << "\n";
      out << "dim  name              expert_std     median        p90        max\n";
      for (int j = 0; j < r.median.size(); ++j) {
        char line[160];
        std::snprintf(line, sizeof line, "%3d  %-16s %10.4g  %10.3g %10.3g %10.3g\n", j, r.dims[j].c_str(),
                      r.expert_std[j], r.median[j], r.p90[j], r.max[j]);
        out << line;
      }
      out << "true return per trajectory (replayed; " << estimated
          << " rows' forward term from recorded velocities): " << JoinFixed(r.returns, 1) << "; mean "
          << FmtFixed(mean_return, 1) << "\n";
      out << "return from recorded velocities only: " << JoinFixed(r.returns_from_velocity, 1) << "; mean "
          << FmtFixed(Mean(r.returns_from_velocity), 1) << "\n";
    }
    return 0;
  } catch (const InputError& e) {
    err << "sim_fidelity: " << e.what() << "\n" << kUsage;
    return 2;
  } catch (const std::exception& e) {
    err << "sim_fidelity: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace evb::sim

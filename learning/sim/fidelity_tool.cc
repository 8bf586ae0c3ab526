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
#include "tools/cli/flags.h"
#include "tools/cli/json.h"

namespace evb::sim {

namespace {

constexpr const char* kAbout =
    "sim_fidelity: replays every usable expert row one environment step (from the recorded state, with the\n"
    "recorded action) and reports the error against the next row per observation dimension in\n"
    "units of the expert's std (median, p90, max), and the true return of each trajectory under\n"
    "the environment's reward. --data DIR reads DIR/ENV-v2.observations.npy and .actions.npy\n"
    "(default DIR: data). --model replays with an edited model file instead of the bundled one.\n"
    "--bench measures env steps per second with uniform random actions in\n"
    "[-1, 1] (reset when an episode ends), N threads each with its own environment (default 1).";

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

// what the command line says; the replay's and the benchmark's options exclude each other
struct Options {
  std::string env, dir = "data", obs_path, act_path, model_path, label;
  int traj_len = 1000;
  long long bench_steps = 0;
  int threads = 1;
  uint64_t seed = 0;
  bool json = false, markdown = false;
};

void AddOptions(CLI::App& app, Options* o) {
  app.add_option("--env", o->env, "Hopper, Walker2d or HalfCheetah")->required();
  CLI::Option* bench = app.add_option("--bench", o->bench_steps, "measure env steps/s: STEPS per thread");
  const std::vector<CLI::Option*> replay = {
      app.add_option("--data", o->dir, "reads DIR/ENV-v2.{observations,actions}.npy")->capture_default_str(),
      app.add_option("--obs", o->obs_path, "observations .npy (instead of --data's)"),
      app.add_option("--act", o->act_path, "actions .npy (instead of --data's)"),
      app.add_option("--traj-len", o->traj_len, "rows per trajectory")->capture_default_str(),
      app.add_option("--model", o->model_path, "replay with this edited model file"),
      app.add_option("--label", o->label, "a label for the JSON line (default: ENV)")};
  for (CLI::Option* r : replay) bench->excludes(r);
  app.add_option("--threads", o->threads, "--bench: threads, each with its own environment")
      ->capture_default_str()
      ->needs(bench);
  app.add_option("--seed", o->seed, "--bench: seeds the random actions")->capture_default_str()->needs(bench);
  app.add_flag("--json", o->json, "one JSON line")->excludes(app.add_flag("--markdown", o->markdown, "one table row"));
}

int RunBench(const Options& o, std::ostream& out) {
  EVB_THROW_UNLESS(o.bench_steps > 0, "--bench needs a positive number of steps per thread");
  EVB_THROW_UNLESS(o.threads >= 1, "--threads must be at least 1");
  const BenchResult b = BenchEnvironment(o.env, o.bench_steps, o.threads, o.seed);
  if (o.json) {
    cli::Json j;
    j["env"] = b.env;
    j["threads"] = b.threads;
    j["steps"] = b.steps;
    j["episodes"] = b.episodes;
    j["seconds"] = b.seconds;
    j["steps_per_second"] = b.steps_per_second;
    out << cli::JsonLine(j) << "\n";
  } else if (o.markdown) {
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
  CLI::App app(kAbout, "sim_fidelity");
  Options o;
  AddOptions(app, &o);
  return cli::RunTool(app, argc, argv, out, err, [&] {
    ModelFileName(o.env);  // an unknown name fails here, naming the valid ones
    if (app.count("--bench") > 0) return RunBench(o, out);
    const std::string& env = o.env;
    const std::string obs_path = o.obs_path.empty() ? o.dir + "/" + env + "-v2.observations.npy" : o.obs_path;
    const std::string act_path = o.act_path.empty() ? o.dir + "/" + env + "-v2.actions.npy" : o.act_path;
    const std::string& model_path = o.model_path;
    const std::string label = o.label.empty() ? env : o.label;
    const bool json = o.json, markdown = o.markdown;
    const int traj_len = o.traj_len;

    const RowMatrix obs = ReadNpy(obs_path);
    const RowMatrix act = ReadNpy(act_path);
    const FidelityReport r =
        MeasureFidelity(env, obs, act, traj_len, model_path.empty() ? nullptr : LoadModelFile(model_path));
    const double mean_return = Mean(r.returns);
    int estimated = 0;
    for (int e : r.estimated_rows) estimated += e;

    if (json) {
      cli::Json j;
      j["label"] = label;
      j["env"] = r.env;
      j["obs"] = obs_path;
      j["model"] = model_path.empty() ? "bundled" : model_path;
      j["rows"] = r.rows;
      j["trajectories"] = r.trajectories;
      j["replayed"] = r.replayed;
      j["skipped_end"] = r.skipped_end;
      j["skipped_clipped"] = r.skipped_clipped;
      j["unhealthy"] = r.unhealthy;
      j["pooled_median"] = r.pooled_median;
      j["pooled_p90"] = r.pooled_p90;
      j["pooled_max"] = r.pooled_max;
      j["pooled_mean"] = r.pooled_mean;
      j["worst_dim"] = r.worst_dim;
      j["dims"] = r.dims;
      j["median"] = ToStd(r.median);
      j["p90"] = ToStd(r.p90);
      j["max"] = ToStd(r.max);
      j["expert_std"] = ToStd(r.expert_std);
      j["returns"] = r.returns;
      j["mean_return"] = mean_return;
      j["estimated_rows"] = estimated;
      j["returns_from_velocity"] = r.returns_from_velocity;
      j["seconds"] = r.seconds;
      out << cli::JsonLine(j) << "\n";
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
  });
}

}  // namespace evb::sim

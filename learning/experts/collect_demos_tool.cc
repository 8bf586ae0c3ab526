// collect_demos: records trajectories of a trained actor in the layout of the bundled demos.
#include "core/base/check.h"
#include "learning/experts/actor_file.h"
#include "learning/experts/commands.h"
#include "learning/experts/demos.h"
#include "tools/cli/flags.h"

namespace evb::experts {

namespace {
constexpr const char* kAbout =
    "collect_demos: records trajectories of a trained actor; writes PREFIX.observations.npy and PREFIX.actions.npy (float64, C order, N trajectories one after\n"
    "another, the policy's raw actions) and PREFIX.json (true return, length and reset seed per\n"
    "trajectory). Only full-length episodes are kept unless --keep-short; shorter ones are retried.";
}  // namespace

int RunCollectDemos(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  CLI::App app(kAbout, "collect_demos");
  std::string actor_path, prefix;
  DemoOptions o;
  app.add_option("--actor", actor_path, "an actor file, e.g. results/experts/Hopper/expert.actor")->required();
  app.add_option("--env", o.env, "Hopper, Walker2d or HalfCheetah")->required();
  app.add_option("--episodes", o.episodes, "trajectories to keep (N)")->capture_default_str();
  app.add_option("--out", prefix, "output prefix, e.g. demos/Hopper")->required();
  app.add_option("--seed", o.seed, "the first episode's reset seed")->capture_default_str();
  app.add_flag("--deterministic", o.deterministic, "act with the policy's mean action");
  app.add_flag("--keep-short", o.keep_short, "keep episodes that end early");
  app.add_option("--max-attempts", o.max_attempts, "episodes tried at most (0: the default)")->capture_default_str();
  return cli::RunTool(app, argc, argv, out, err, [&] {

    const rl::Agent agent = LoadActorFile(actor_path);
    const DemoSet demos = CollectDemos(o, agent);
    const std::string sidecar = WriteDemos(prefix, o, actor_path, demos);
    // the returns on stdout, one line per trajectory, and the sidecar's JSON
    for (const Episode& e : demos.kept)
      err << "collect_demos: trajectory seed " << e.seed << ": " << e.length << " steps, true return "
          << e.true_return << "\n";
    err << "collect_demos: kept " << demos.kept.size() << " of " << demos.attempts << " episodes; wrote "
        << prefix << ".{observations,actions}.npy and " << prefix << ".json\n";
    out << sidecar;
    return 0;
  });
}

}  // namespace evb::experts

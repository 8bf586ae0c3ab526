// collect_demos: records trajectories of a trained actor in the layout of the bundled demos.
#include "core/base/check.h"
#include "learning/experts/actor_file.h"
#include "learning/experts/commands.h"
#include "learning/experts/demos.h"
#include "tools/cli/args.h"

namespace evb::experts {

namespace {
constexpr const char* kUsage =
    "usage: collect_demos --actor FILE --env ENV --episodes N --out PREFIX [--seed S] [--deterministic]\n"
    "                     [--keep-short] [--max-attempts M]\n"
    "writes PREFIX.observations.npy and PREFIX.actions.npy (float64, C order, N trajectories one after\n"
    "another, the policy's raw actions) and PREFIX.json (true return, length and reset seed per\n"
    "trajectory). Only full-length episodes are kept unless --keep-short; shorter ones are retried.\n";
}  // namespace

int RunCollectDemos(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  return tools::RunTool("collect_demos", kUsage, argc, argv, out, err, [&](tools::Args& args) {
    const std::string actor_path =
        args.TakeRequired("actor", "an actor file, e.g. results/experts/Hopper/expert.actor");
    DemoOptions o;
    o.env = args.TakeRequired("env", "Hopper, Walker2d or HalfCheetah");
    o.episodes = static_cast<int>(args.TakeInt("episodes", o.episodes));
    const std::string prefix = args.TakeRequired("out", "output prefix, e.g. demos/Hopper");
    o.seed = static_cast<uint64_t>(args.TakeInt("seed", 0));
    o.deterministic = args.TakeFlag("deterministic");
    o.keep_short = args.TakeFlag("keep-short");
    o.max_attempts = static_cast<int>(args.TakeInt("max-attempts", 0));
    args.RejectRest("collect_demos");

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

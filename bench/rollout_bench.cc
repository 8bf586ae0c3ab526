// Rollout throughput (issue 6, part 4): environment steps per second of a rollout worker's work
// (collect a batch of steps with a policy, then the learned reward of every row) with the reward
// from a running reward_server against the same model scored in this process. The collection is
// the rollout worker's own (rl::RolloutCollector); the server path is the worker's too (chunks of
// --chunk-rows sent at once with RewardClient::ScoreAsync). Each round runs both modes on the same
// seeds, so the comparison is side by side; prints one JSON line per mode.
//
//   build/bin/rollout_bench --model-file M --model NAME --lcm-url URL [--env Hopper]
//       [--actor A.actor] [--steps 4096] [--rounds 10] [--chunk-rows 4096] [--mode both|local|server]
#include <chrono>
#include <iostream>
#include <memory>
#include <vector>

#include "client/reward_client.h"
#include "core/base/check.h"
#include "core/metrics.h"
#include "learning/experts/actor_file.h"
#include "core/model_file.h"
#include "learning/rl/rollout.h"
#include "learning/sim/locomotion.h"
#include "tools/cli/json.h"
#include "client/client_options.h"

namespace evb {
namespace {

constexpr const char* kAbout =
    "rollout_bench: environment steps/s of collecting N steps and rewarding them: from reward_server model NAME\n"
    "(it must hold the model in M) and from M in this process. --actor: the policy (default: a fresh\n"
    "one, whose episodes end early).";

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

struct Totals {
  double collect_s = 0, score_s = 0;
  int64_t steps = 0, rounds = 0;
  std::vector<double> round_rates;
};

int Run(int argc, const char* const* argv) {
  CLI::App app(kAbout, "rollout_bench");
  std::string model_file, model_name, env_name = "Hopper", actor, mode = "both";
  int steps = 4096, rounds = 10, chunk = 4096;
  long long threads = 0;
  tools::ClientOptions connection;
  app.add_option("--model-file", model_file, "the reward model file")->required();
  app.add_option("--model", model_name, "the server's name for it (the server mode)");
  app.add_option("--env", env_name)->capture_default_str();
  app.add_option("--actor", actor, "the policy (default: a fresh one)");
  app.add_option("--steps", steps, "steps per round")->capture_default_str();
  app.add_option("--rounds", rounds)->capture_default_str();
  app.add_option("--chunk-rows", chunk, "rows per reward request")->capture_default_str();
  app.add_option("--mode", mode, "both, local or server")->capture_default_str();
  tools::AddClientOptions(app, &connection, 8, std::chrono::milliseconds(30000));
  cli::AddThreadsOption(app, &threads);
  return cli::RunTool(
      app, argc, argv, std::cout, std::cerr, [&] {
        const client::ClientConfig config = connection.Config();
        const auto thread_limit = cli::LimitThreads(threads);
        EVB_THROW_UNLESS(steps >= 1 && rounds >= 1 && chunk >= 1,
                         "--steps, --rounds and --chunk-rows must be positive");
        EVB_THROW_UNLESS(mode == "both" || mode == "local" || mode == "server",
                         "--mode must be both, local or server, got '" << mode << "'");
        const bool local = mode != "server", server = mode != "local";
        EVB_THROW_UNLESS(!server || !model_name.empty(), "--model NAME is needed for the server mode");

        const RewardModel model = LoadModel(model_file);
        auto env = sim::MakeEnvironment(env_name);
        rl::Agent agent = actor.empty() ? rl::Agent::Make(env->obs_dim(), env->act_dim(), {}, {}, 1)
                                        : experts::LoadActorFile(actor);
        std::unique_ptr<client::RewardClient> client;
        if (server) client = std::make_unique<client::RewardClient>(config);

        rl::RolloutCollector collector(*env);
        Totals totals[2];                    // 0 local, 1 server
        for (int r = -1; r < rounds; ++r) {  // round -1 warms up (not counted)
          for (int m = 0; m < 2; ++m) {
            if ((m == 0 && !local) || (m == 1 && !server)) continue;
            Rng rng(1000 + static_cast<uint64_t>(r + 1));
            collector.AbandonEpisode();
            const auto t0 = Clock::now();
            rl::RolloutBatch batch = collector.Collect(agent, steps, rng);
            const double collect = Since(t0);
            const auto t1 = Clock::now();
            Vector reward(batch.steps());
            if (m == 0) {
              Vector omega;
              model.Score(ConcatRows(batch.obs, batch.env_act), &omega, &reward);
            } else {
              std::vector<std::future<client::ScoreResult>> parts;
              for (Eigen::Index at = 0; at < batch.steps(); at += chunk) {
                const Eigen::Index n = std::min<Eigen::Index>(chunk, batch.steps() - at);
                parts.push_back(client->ScoreAsync(model_name, batch.obs.middleRows(at, n),
                                                   batch.env_act.middleRows(at, n)));
              }
              for (size_t k = 0; k < parts.size(); ++k) {
                client::ScoreResult res = parts[k].get();
                EVB_THROW_UNLESS(res.ok(), "reward_server did not score a chunk: "
                                               << client::ScoreStatusName(res.status) << ": " << res.error);
                reward.segment(static_cast<Eigen::Index>(k) * chunk, res.reward.size()) = res.reward;
              }
            }
            const double score = Since(t1);
            if (r < 0) continue;
            Totals& t = totals[m];
            t.collect_s += collect, t.score_s += score, t.steps += batch.steps(), ++t.rounds;
            t.round_rates.push_back(static_cast<double>(batch.steps()) / (collect + score));
          }
        }
        for (int m = 0; m < 2; ++m) {
          const Totals& t = totals[m];
          if (t.rounds == 0) continue;
          Vector rates =
              Eigen::Map<const Vector>(t.round_rates.data(), static_cast<Eigen::Index>(t.round_rates.size()));
          cli::Json o;
          o["bench"] = "rollout";
          o["mode"] = m == 0 ? "local" : "server";
          o["env"] = env_name;
          o["steps_per_round"] = steps;
          o["rounds"] = t.rounds;
          o["chunk_rows"] = chunk;
          o["env_steps_per_s"] = static_cast<double>(t.steps) / (t.collect_s + t.score_s);
          o["median_round_steps_per_s"] = Quantile(rates, 0.5);
          o["collect_steps_per_s"] = static_cast<double>(t.steps) / t.collect_s;
          o["score_ms_per_round"] = 1e3 * t.score_s / static_cast<double>(t.rounds);
          o["collect_ms_per_round"] = 1e3 * t.collect_s / static_cast<double>(t.rounds);
          std::cout << cli::JsonLine(o) << "\n";
        }
        return 0;
      });
}

}  // namespace
}  // namespace evb

int main(int argc, char** argv) { return evb::Run(argc, argv); }

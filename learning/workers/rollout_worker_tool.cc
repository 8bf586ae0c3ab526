// rollout_worker: a rollout worker serving a learner's policy updates over LCM.
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <condition_variable>
#include <cstdlib>
#include <mutex>
#include <thread>

#include "core/base/check.h"
#include "protocol/endpoints.h"
#include "client/client_options.h"
#include "client/sharded_client.h"
#include "learning/workers/commands.h"
#include "learning/workers/rollout_worker.h"

namespace evb::workers {

namespace {
constexpr const char* kAbout =
    "rollout_worker: serves a learner (train_imitation): for each policy update it collects its share of the steps in ENV\n"
    "(Hopper, Walker2d, HalfCheetah), gets the learned rewards from reward_server's model NAME and\n"
    "publishes the batch. Policy updates arrive on the reward URL's udpm port + 2, batches go out on\n"
    "port + 3 (docs/workers.md). With --shards, the rewards come from the shard that serves NAME\n"
    "(deploy/README.md, \"Sharding\") and --lcm-url only places the rollout traffic. Runs until SIGTERM\n"
    "or SIGINT, then exits 0 (a batch in progress is abandoned if it is not done within 2 s).";
constexpr std::chrono::milliseconds kStopGrace{2000};
}  // namespace

int RunRolloutWorker(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  CLI::App app(kAbout, "rollout_worker");
  WorkerConfig config;
  tools::ClientOptions connection;
  long long thread_count = 0;
  std::string shard_urls, shard_by = "model";
  app.add_option("--env", config.env, "the environment: Hopper, Walker2d or HalfCheetah")->required();
  app.add_option("--model", config.model, "the reward_server model of the learned reward")->required();
  app.add_option("--worker-id", config.worker_id, "this worker's share of the steps (0 .. N-1)")
      ->capture_default_str();
  app.add_option("--seed", config.seed, "seeds the episodes' resets")->capture_default_str();
  app.add_option("--policy-channel", config.policy_channel)->capture_default_str();
  app.add_option("--batch-channel", config.batch_channel)->capture_default_str();
  app.add_option("--reward-chunk-rows", config.reward_chunk_rows, "rows per reward request")->capture_default_str();
  app.add_option("--shards", shard_urls,
                 "reward servers, comma-separated, each REQUEST_URL or REQUEST_URL|REPLY_URL: NAME's shard answers");
  app.add_option("--shard-by", shard_by, "model or client")->capture_default_str();
  tools::AddClientOptions(app, &connection, 8, std::chrono::milliseconds(30000));
  cli::AddThreadsOption(app, &thread_count);
  return cli::RunTool(app, argc, argv, out, err, [&] {
    client::ClientConfig client_config = connection.Config();
    const std::shared_ptr<void> threads = cli::LimitThreads(thread_count);
    client_config.lcm_url = protocol::ResolveLcmUrl(client_config.lcm_url);
    // one key for the reward traffic and the rollout traffic
    config.auth_key = client_config.auth_key;
    config.auth_window = client_config.auth_window;
    const RolloutUrls urls = RolloutUrlsFor(client_config.lcm_url);

    // signals stay pending (blocked in every thread) and are polled between updates
    sigset_t signals;
    sigemptyset(&signals);
    sigaddset(&signals, SIGTERM);
    sigaddset(&signals, SIGINT);
    pthread_sigmask(SIG_BLOCK, &signals, nullptr);

    auto policy_lcm = std::make_shared<lcm::LCM>(urls.policy_url);
    EVB_THROW_UNLESS(policy_lcm->good(), protocol::LcmOpenError(urls.policy_url) << " for policy updates");
    auto batch_lcm = std::make_shared<lcm::LCM>(urls.batch_url);
    EVB_THROW_UNLESS(batch_lcm->good(), protocol::LcmOpenError(urls.batch_url) << " for rollout batches");
    // the rewards: from the one server at --lcm-url, or from the model's shard
    const client::ModelClient reward_client(config.model, shard_urls, shard_by, client_config);
    client::RewardClient& rewards = reward_client.get();
    RolloutWorker worker(policy_lcm, batch_lcm, rewards, config, &err);
    err << "rollout_worker " << config.worker_id << ": event=start env=" << config.env
        << " model=" << config.model << " instance=" << worker.config().instance_id << " reward_url=" << reward_client.url()
        << " shards=" << reward_client.shards() << " policy_url=" << urls.policy_url
        << " batch_url=" << urls.batch_url << " client_id=" << rewards.client_id() << std::endl;
    // a watcher takes SIGTERM / SIGINT: the worker stops between updates, and a batch still in
    // progress after kStopGrace (e.g. waiting out a reward deadline of a server that is gone) is
    // abandoned: a worker holds nothing that a learner cannot ask for again
    std::atomic<int> signal_seen{0};
    std::mutex mutex;
    std::condition_variable stopped_cv;
    bool stopped = false;
    std::thread watcher([&] {
      int sig = 0;
      sigwait(&signals, &sig);
      signal_seen = sig;
      std::unique_lock<std::mutex> lock(mutex);
      if (stopped_cv.wait_for(lock, kStopGrace, [&] { return stopped; })) return;
      err << "rollout_worker " << config.worker_id << ": event=stop signal=" << sig
          << " abandoned=batch_in_progress (still busy " << kStopGrace.count() << " ms after the signal)"
          << std::endl;
      std::_Exit(0);
    });
    const auto finish_watcher = [&] {
      {
        std::lock_guard<std::mutex> lock(mutex);
        stopped = true;
      }
      stopped_cv.notify_all();
      if (signal_seen == 0) ::kill(::getpid(), SIGTERM);  // wakes the watcher's sigwait
      watcher.join();
    };
    try {
      worker.Serve([&] { return signal_seen != 0; });
    } catch (...) {
      finish_watcher();
      throw;
    }
    finish_watcher();
    const WorkerCounters c = worker.counters();
    err << "rollout_worker " << config.worker_id << ": event=stop signal=" << signal_seen.load()
        << " updates=" << c.updates << " batches=" << c.batches << " failed=" << c.failed
        << " resends=" << c.resends << " not_for_me=" << c.not_for_me << " stale=" << c.stale
        << " decode_errors=" << c.decode_errors << " auth_rejected=" << c.auth_rejected << std::endl;
    return 0;
  });
}

}  // namespace evb::workers

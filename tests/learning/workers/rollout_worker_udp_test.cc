// Integration over real UDP multicast (label: integration): reward_server and rollout_worker run
// as their own processes; the test is the learner (a RolloutPool on the rollout ports). The
// learned rewards the worker returns must equal RewardModel::Score on the worker's recorded
// (s_t, executed a_t) rows bit for bit, and train_imitation must run a short training with
// spawned workers end to end. Skips, saying why, where host-only multicast is not available.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <sstream>
#include <thread>

#include "core/model.h"
#include "core/model_file.h"
#include "protocol/endpoints.h"
#include "protocol/shards.h"
#include "learning/rl/agent.h"
#include "learning/sim/locomotion.h"
#include "tests/support/expert_data.h"
#include "tests/support/process.h"
#include "tests/support/scratch_dir.h"
#include "learning/learner/rollout_pool.h"
#include "learning/learner/server_check.h"

namespace evb::workers {
namespace {

using namespace evb::learner;  // the pool (the test is the learner)

using testing_support::ChildProcess;
using namespace std::chrono_literals;

class RolloutWorkerUdpTest : public ::testing::Test {
 protected:
  // first: removed after the processes writing into it are gone
  testing_support::ScratchDir scratch_{"evb_rollout_udp_"};
  void SetUp() override {
    // four ports of this process's own (reward requests, replies, policy updates, batches),
    // outside the ranges of reward_server_udp_test (20000-27999) and of imitate's runs (30000 and
    // up: a running experiment grid once answered this test's policy updates)
    port_ = 12000 + static_cast<int>(::getpid() % 2000) * 4;
    url_ = "udpm://239.255.76.67:" + std::to_string(port_) + "?ttl=0&recv_buf_size=4194304";
    {
      lcm::LCM probe(url_);
      if (!probe.good())
        GTEST_SKIP() << "no UDP multicast here (lcm_create failed for " << url_
                     << "; needs a multicast route, e.g. ip route add 224.0.0.0/4 dev lo)";
    }
    dir_ = scratch_.path();
    const auto e = testing_support::LoadExpert("Hopper", 1000);
    model_path_ = dir_ + "hopper.model";
    testing_support::SaveSmallEvbModel({e.obs, e.act}, model_path_);
    server_ = std::make_unique<ChildProcess>(
        std::vector<std::string>{Bin("bin/reward_server"), "--model", "hopper=" + model_path_, "--lcm-url",
                                 url_, "--status-period-ms", "50"},
        dir_ + "server.log");
    ASSERT_TRUE(server_->started());
    ASSERT_NO_THROW(WaitForRewardServer(protocol::ReplyUrlFor(url_), protocol::kDefaultStatusChannel,
                                        "hopper", 11, 3, 10s))
        << Log(server_->log_path());
  }
  void TearDown() override {
    if (server_) {
      server_->Signal(SIGTERM);
      EXPECT_EQ(server_->Wait(10s), 0) << Log(server_->log_path());
    }
  }

  static std::string Bin(const std::string& rel) { return std::string(EVB_BINARY_DIR) + "/" + rel; }
  // a short train_imitation run on the fixture's server, evaluation off, and extra options
  std::vector<std::string> LearnerArgs(const std::string& out, int workers, int steps,
                                       const std::vector<std::string>& extra) const {
    std::vector<std::string> argv = {Bin("bin/train_imitation"),
                                     "--env",
                                     "Hopper",
                                     "--model",
                                     "hopper",
                                     "--workers",
                                     std::to_string(workers),
                                     "--steps",
                                     std::to_string(steps),
                                     "--eval-episodes",
                                     "0",
                                     "--lcm-url",
                                     url_,
                                     "--out",
                                     out,
                                     "--rerequest-ms",
                                     "300"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return argv;
  }
  // two shards: the fixture's server, and one where nothing runs (ports 11000-11999, outside the
  // fixture's quartets), in the order that puts the fixture's server on the shard of "hopper"
  // when placing by model: a request that goes to the wrong shard is never answered
  std::string TwoShards() const {
    const std::string dead = "udpm://239.255.76.68:" + std::to_string(11000 + (::getpid() % 500) * 2) + "?ttl=0";
    const size_t live = protocol::ShardMap::Parse(url_ + "," + dead, "model").ShardOf("hopper");
    return live == 0 ? url_ + "," + dead : dead + "," + url_;
  }
  static std::string Log(const std::string& path) {
    std::ifstream in(path);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }

  int port_ = 0;
  std::string url_, dir_, model_path_;
  std::unique_ptr<ChildProcess> server_;
};

TEST_F(RolloutWorkerUdpTest, AWorkerProcessReturnsExactlyTheServersRewards) {
  ChildProcess worker({Bin("bin/rollout_worker"), "--env", "Hopper", "--model", "hopper", "--worker-id",
                       "0", "--lcm-url", url_, "--threads", "1"},
                      dir_ + "worker.log");
  ASSERT_TRUE(worker.started());
  const RolloutUrls urls = RolloutUrlsFor(url_);
  auto policy_lcm = std::make_shared<lcm::LCM>(urls.policy_url);
  auto batch_lcm = std::make_shared<lcm::LCM>(urls.batch_url);
  PoolConfig config;
  config.env = "Hopper";
  config.model = "hopper";
  config.num_workers = 1;
  config.total_steps = 700;
  config.rerequest_interval = 200ms;  // the worker may still be starting: re-requests reach it
  config.deadline = 30s;
  RolloutPool pool(policy_lcm, batch_lcm, config);
  const rl::Agent agent = rl::Agent::Make(11, 3, rl::PolicyOptions{}, rl::ValueOptions{}, 3);
  const RewardModel model = LoadModel(model_path_);
  for (int64_t it = 1; it <= 2; ++it) {
    Collection c;
    ASSERT_NO_THROW(c = pool.Collect(agent, it)) << Log(worker.log_path());
    ASSERT_EQ(c.batch.steps(), 700);
    Vector omega, reward;
    model.Score(ConcatRows(c.batch.obs, c.batch.env_act), &omega, &reward);
    for (Eigen::Index i = 0; i < reward.size(); ++i)
      ASSERT_EQ(c.batch.reward[i], reward[i]) << "iteration " << it << " row " << i;
    EXPECT_NE(c.batch.reward, c.batch.true_reward);
    ASSERT_EQ(c.reports.size(), 1u);
    EXPECT_GT(c.reports[0].env_steps_per_second, 0.0);
  }
  worker.Signal(SIGTERM);
  EXPECT_EQ(worker.Wait(10s), 0) << Log(worker.log_path());
  const std::string log = Log(worker.log_path());
  EXPECT_NE(log.find("event=stop signal=15"), std::string::npos) << log;
  EXPECT_NE(log.find("batches=2"), std::string::npos) << log;
}

TEST_F(RolloutWorkerUdpTest, AWorkerWithShardsScoresOnTheModelsShardExactly) {
  // --lcm-url places the rollout traffic; the rewards come from the shard of the model
  ChildProcess worker({Bin("bin/rollout_worker"), "--env", "Hopper", "--model", "hopper", "--worker-id", "0",
                       "--lcm-url", url_, "--shards", TwoShards(), "--threads", "1", "--deadline-ms", "20000"},
                      dir_ + "worker_shards.log");
  ASSERT_TRUE(worker.started());
  const RolloutUrls urls = RolloutUrlsFor(url_);
  PoolConfig config;
  config.env = "Hopper";
  config.model = "hopper";
  config.num_workers = 1;
  config.total_steps = 500;
  config.rerequest_interval = 200ms;
  config.deadline = 30s;
  RolloutPool pool(std::make_shared<lcm::LCM>(urls.policy_url), std::make_shared<lcm::LCM>(urls.batch_url), config);
  const rl::Agent agent = rl::Agent::Make(11, 3, rl::PolicyOptions{}, rl::ValueOptions{}, 5);
  Collection c;
  ASSERT_NO_THROW(c = pool.Collect(agent, 1)) << Log(worker.log_path());
  ASSERT_EQ(c.batch.steps(), 500);
  Vector omega, reward;
  LoadModel(model_path_).Score(ConcatRows(c.batch.obs, c.batch.env_act), &omega, &reward);
  for (Eigen::Index i = 0; i < reward.size(); ++i) ASSERT_EQ(c.batch.reward[i], reward[i]) << "row " << i;
  worker.Signal(SIGTERM);
  EXPECT_EQ(worker.Wait(10s), 0) << Log(worker.log_path());
  const std::string log = Log(worker.log_path());
  EXPECT_NE(log.find(" reward_url=" + url_ + " shards=2 "), std::string::npos) << log;
  EXPECT_NE(log.find("batches=1 failed=0"), std::string::npos) << log;
}

TEST_F(RolloutWorkerUdpTest, TrainImitationWithShardsHandsThemToItsWorkers) {
  const std::string out = dir_ + "sharded";
  ChildProcess learner(LearnerArgs(out, 2, 300, {"--iterations", "1", "--shards", TwoShards()}),
                       dir_ + "learner_sharded.log");
  ASSERT_EQ(learner.Wait(120s), 0) << Log(learner.log_path());
  for (int k = 0; k < 2; ++k) {
    const std::string wlog = Log(out + "/workers/worker_" + std::to_string(k) + ".log");
    EXPECT_NE(wlog.find(" reward_url=" + url_ + " shards=2 "), std::string::npos) << wlog;
    EXPECT_NE(wlog.find("batches=1 failed=0"), std::string::npos) << wlog;
  }
  // by client, a worker may use either shard: the start-up check waits for both and names the
  // one that does not answer
  ChildProcess by_client(LearnerArgs(dir_ + "by_client", 1, 300,
                                     {"--shards", TwoShards(), "--shard-by", "client", "--server-timeout-ms", "300"}),
                         dir_ + "learner_by_client.log");
  EXPECT_EQ(by_client.Wait(30s), 2) << Log(by_client.log_path());
  const std::string log = Log(by_client.log_path());
  EXPECT_NE(log.find(" of 2 (udpm://239.255.76.68:"), std::string::npos) << log;
  EXPECT_NE(log.find("start reward_server --model hopper=PATH"), std::string::npos) << log;
  // a malformed shard list is refused before anything starts
  ChildProcess bad(LearnerArgs(dir_ + "bad", 1, 300, {"--shards", url_ + "," + url_}), dir_ + "learner_bad.log");
  EXPECT_EQ(bad.Wait(30s), 2) << Log(bad.log_path());
}

TEST_F(RolloutWorkerUdpTest, TrainImitationSpawnsWorkersAndTrains) {
  const std::string out = dir_ + "run";
  ChildProcess learner({Bin("bin/train_imitation"), "--env", "Hopper", "--model", "hopper", "--workers",
                        "2", "--iterations", "2", "--steps", "300", "--eval-episodes", "2", "--lcm-url", url_,
                        "--out", out, "--rerequest-ms", "300"},
                       dir_ + "learner.log");
  ASSERT_EQ(learner.Wait(120s), 0) << Log(learner.log_path());
  const std::string log = Log(learner.log_path());
  EXPECT_NE(log.find("iter 2  steps 600"), std::string::npos) << log;
  EXPECT_NE(log.find("learner: done, 2 iterations"), std::string::npos) << log;
  // one CSV row per iteration after the header, a checkpoint, both workers stopped by SIGTERM
  std::ifstream csv(out + "/progress.csv");
  int lines = 0;
  for (std::string line; std::getline(csv, line);) ++lines;
  EXPECT_EQ(lines, 3);
  EXPECT_TRUE(std::ifstream(out + "/checkpoint").good());
  EXPECT_NE(log.find("learner: evaluation, 2 episodes with the mean action: true return"), std::string::npos)
      << log;
  EXPECT_NE(Log(out + "/final.json").find("\"eval_true_return_mean\":"), std::string::npos)
      << Log(out + "/final.json");
  for (int k = 0; k < 2; ++k) {
    const std::string wlog = Log(out + "/workers/worker_" + std::to_string(k) + ".log");
    EXPECT_NE(wlog.find("event=stop signal=15"), std::string::npos) << wlog;
  }
}

TEST_F(RolloutWorkerUdpTest, TrainImitationWithAKeySealsRewardAndRolloutTraffic) {
  // the fixture's server has no key: replaced by one that has
  server_->Signal(SIGTERM);
  ASSERT_EQ(server_->Wait(10s), 0) << Log(server_->log_path());
  const std::string key_file = dir_ + "shared.key";
  {
    std::ofstream key(key_file);
    key << "a-shared-key-of-at-least-32-bytes-for-the-test\n";
  }
  ASSERT_EQ(::chmod(key_file.c_str(), 0600), 0);
  server_ = std::make_unique<ChildProcess>(
      std::vector<std::string>{Bin("bin/reward_server"), "--model", "hopper=" + model_path_, "--lcm-url",
                               url_, "--status-period-ms", "50", "--auth-key-file", key_file},
      dir_ + "server_keyed.log");
  ASSERT_TRUE(server_->started());
  const std::string out = dir_ + "run_keyed";
  ChildProcess learner(LearnerArgs(out, 2, 300, {"--iterations", "2", "--auth-key-file", key_file}),
                       dir_ + "learner_keyed.log");
  ASSERT_EQ(learner.Wait(120s), 0) << Log(learner.log_path()) << Log(server_->log_path());
  const std::string log = Log(learner.log_path());
  EXPECT_NE(log.find("learner: done, 2 iterations"), std::string::npos) << log;
  EXPECT_NE(log.find("refused by authentication 0"), std::string::npos) << log;
  for (int k = 0; k < 2; ++k) {
    const std::string wlog = Log(out + "/workers/worker_" + std::to_string(k) + ".log");
    EXPECT_NE(wlog.find("batches=2"), std::string::npos) << wlog;
    EXPECT_NE(wlog.find("auth_rejected=0"), std::string::npos) << wlog;
  }
  // a worker without the key hears the keyed learner's updates and refuses them, naming the key
  ChildProcess keyless({Bin("bin/rollout_worker"), "--env", "Hopper", "--model", "hopper", "--worker-id",
                        "0", "--lcm-url", url_, "--threads", "1"},
                       dir_ + "keyless_worker.log");
  ASSERT_TRUE(keyless.started());
  std::this_thread::sleep_for(500ms);
  const std::string out2 = dir_ + "run_keyed_2";
  ChildProcess learner2(
      LearnerArgs(out2, 1, 100,
                  {"--iterations", "1", "--no-spawn", "--deadline-ms", "1500", "--auth-key-file", key_file}),
      dir_ + "learner_keyed_2.log");
  EXPECT_NE(learner2.Wait(60s), 0) << Log(learner2.log_path());
  keyless.Signal(SIGTERM);
  EXPECT_EQ(keyless.Wait(10s), 0);
  const std::string klog = Log(keyless.log_path());
  EXPECT_NE(klog.find("batches=0"), std::string::npos) << klog;
  EXPECT_NE(klog.find("decode_errors=0"), std::string::npos) << klog;  // not "undecodable"
  EXPECT_EQ(klog.find("auth_rejected=0"), std::string::npos) << klog;
  EXPECT_NE(klog.find("sealed_but_no_key"), std::string::npos) << klog;
}

TEST_F(RolloutWorkerUdpTest, TrainImitationResumesFromItsCheckpointAndExtendsTheRun) {
  const std::string out = dir_ + "resume";
  auto with = [&](const std::vector<std::string>& extra) { return LearnerArgs(out, 1, 200, extra); };
  {
    ChildProcess first(with({"--iterations", "2"}), dir_ + "resume1.log");
    ASSERT_EQ(first.Wait(120s), 0) << Log(first.log_path());
  }
  {
    // the same directory again without --resume is refused, naming the flag
    ChildProcess again(with({"--iterations", "2"}), dir_ + "resume2.log");
    EXPECT_EQ(again.Wait(60s), 2) << Log(again.log_path());
    EXPECT_NE(Log(again.log_path()).find("already holds a run"), std::string::npos) << Log(again.log_path());
  }
  ChildProcess resumed(with({"--iterations", "4", "--resume"}), dir_ + "resume3.log");
  ASSERT_EQ(resumed.Wait(120s), 0) << Log(resumed.log_path());
  const std::string log = Log(resumed.log_path());
  EXPECT_NE(log.find("resuming " + out + " at iteration 2 (400 steps)"), std::string::npos) << log;
  EXPECT_EQ(log.find("iter 2  steps"), std::string::npos) << log;
  EXPECT_NE(log.find("iter 4  steps 800"), std::string::npos) << log;
  // the log holds iterations 1 to 4 once each
  std::ifstream csv(out + "/progress.csv");
  std::string line;
  std::getline(csv, line);
  std::vector<std::string> firsts;
  while (std::getline(csv, line)) firsts.push_back(line.substr(0, line.find(',')));
  EXPECT_EQ(firsts, (std::vector<std::string>{"1", "2", "3", "4"}));
}

TEST_F(RolloutWorkerUdpTest, TrainImitationStopsWhenASpawnedWorkerExits) {
  // a "worker" that exits at once: the run ends with its exit code, not at the deadline
  ChildProcess learner({Bin("bin/train_imitation"), "--env", "Hopper", "--model", "hopper", "--workers",
                        "1", "--lcm-url", url_, "--out", dir_ + "exits", "--worker-bin", "/bin/false"},
                       dir_ + "learner_exits.log");
  EXPECT_EQ(learner.Wait(60s), 3) << Log(learner.log_path());
  EXPECT_NE(Log(learner.log_path()).find("rollout_worker 0 (pid "), std::string::npos)
      << Log(learner.log_path());
  EXPECT_NE(Log(learner.log_path()).find(") exited with code 1; see"), std::string::npos);
}

TEST_F(RolloutWorkerUdpTest, TrainImitationSaysWhenNoServerAnswers) {
  // the server stopped: the start-up check names the fix
  server_->Signal(SIGTERM);
  ASSERT_EQ(server_->Wait(10s), 0) << Log(server_->log_path());
  server_.reset();
  ChildProcess learner({Bin("bin/train_imitation"), "--env", "Hopper", "--model", "hopper", "--workers",
                        "1", "--lcm-url", url_, "--out", dir_ + "none", "--server-timeout-ms", "300"},
                       dir_ + "learner_none.log");
  EXPECT_EQ(learner.Wait(30s), 2);
  EXPECT_NE(
      Log(learner.log_path()).find("start reward_server --model hopper=PATH with the same --lcm-url first"),
      std::string::npos)
      << Log(learner.log_path());
}

}  // namespace
}  // namespace evb::workers

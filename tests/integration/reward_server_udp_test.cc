// Integration over real UDP multicast (label: integration): reward_server runs as its own
// process and reward_client processes score through it. Checks that several clients at once
// get exactly the offline scores, that the clients ride out the server being killed and
// restarted mid-run, and that garbage on the server's port does not stop it. Skips, saying
// why, where host-only multicast is not available.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/stat.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <fstream>
#include <future>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>

#include "client/reward_client.h"
#include "core/fit.h"
#include "core/io/npy.h"
#include "core/model_file.h"
#include "evblcm/reward_reply.hpp"
#include "evblcm/reward_request.hpp"
#include "evblcm/server_status.hpp"
#include "protocol/endpoints.h"
#include "protocol/udp_buffers.h"
#include "tests/support/expert_data.h"
#include "tests/support/http_get.h"
#include "tests/support/process.h"
#include "tests/support/scratch_dir.h"

namespace evb {
namespace {

using testing_support::ChildProcess;
using namespace std::chrono_literals;

// the latest server_status seen on the reply port, pumped on its own thread
class StatusWatcher {
 public:
  explicit StatusWatcher(const std::string& reply_url) : lcm_(reply_url) {
    if (!lcm_.good()) return;
    lcm_.subscribe(protocol::kDefaultStatusChannel, &StatusWatcher::Handle, this);
    pump_ = std::thread([this] {
      while (running_) lcm_.handleTimeout(20);
    });
  }
  ~StatusWatcher() {
    running_ = false;
    if (pump_.joinable()) pump_.join();
  }
  void Handle(const lcm::ReceiveBuffer*, const std::string&, const evblcm::server_status* s) {
    std::lock_guard<std::mutex> lock(mutex_);
    latest_ = *s;
    ++seen_;
  }
  // waits until a status from a server other than `not_id` satisfies pred
  template <typename Pred>
  bool WaitFor(Pred pred, std::chrono::milliseconds timeout, evblcm::server_status* out = nullptr) {
    const auto give_up = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < give_up) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (seen_ > 0 && pred(latest_)) {
          if (out) *out = latest_;
          return true;
        }
      }
      std::this_thread::sleep_for(5ms);
    }
    return false;
  }

 private:
  lcm::LCM lcm_;
  std::thread pump_;
  std::atomic<bool> running_{true};
  std::mutex mutex_;
  evblcm::server_status latest_;
  int seen_ = 0;
};

class RewardServerUdpTest : public ::testing::Test {
 protected:
  // first: removed after the processes writing into it are gone
  testing_support::ScratchDir scratch_{"evb_udp_"};
  void SetUp() override {
    // a port pair of this process's own, so parallel test runs never hear each other; below
    // 30000, where imitate's servers and workers never are (learning/imitation/server_process.cc), so a
    // running experiment grid is not heard either
    port_ = 20000 + static_cast<int>(::getpid() % 2000) * 4 + next_port_offset_++ * 2 % 4;
    url_ = "udpm://239.255.76.67:" + std::to_string(port_) + "?ttl=0&recv_buf_size=4194304";
    reply_url_ = protocol::ReplyUrlFor(url_);
    {
      lcm::LCM probe(url_);
      if (!probe.good())
        GTEST_SKIP() << "no UDP multicast here (lcm_create failed for " << url_
                     << "; needs a multicast route, e.g. ip route add 224.0.0.0/4 dev lo)";
    }
    dir_ = scratch_.path();
    const auto e = testing_support::LoadExpert("Hopper", 4000);
    model_path_ = dir_ + "hopper.model";
    testing_support::SaveSmallEvbModel({e.obs.topRows(1000), e.act.topRows(1000)}, model_path_);
    model_ = std::make_unique<RewardModel>(LoadModel(model_path_));
    // each client scores its own rows: a trajectory with its actions perturbed by a seeded noise
    for (int c = 0; c < kClients; ++c) {
      RowMatrix obs = e.obs.middleRows(1000 * c, 1000), act = e.act.middleRows(1000 * c, 1000);
      std::mt19937_64 rng(100 + c);
      std::normal_distribution<double> noise(0.0, 0.2);
      for (Eigen::Index i = 0; i < act.size(); ++i) act.data()[i] += noise(rng);
      WriteNpy(Path("obs", c), obs);
      WriteNpy(Path("act", c), act);
      Vector omega, reward;
      model_->Score(ConcatRows(obs, act), &omega, &reward);
      RowMatrix expected(1000, 2);
      expected.col(0) = omega;
      expected.col(1) = reward;
      expected_.push_back(expected);
    }
  }

  std::string Path(const std::string& what, int c) const { return dir_ + what + std::to_string(c) + ".npy"; }
  static std::string Bin(const std::string& rel) { return std::string(EVB_BINARY_DIR) + "/" + rel; }

  std::unique_ptr<ChildProcess> StartServer(const std::string& log,
                                            const std::vector<std::string>& extra = {}) {
    std::vector<std::string> argv{
        Bin("bin/reward_server"), "--model", "hopper=" + model_path_, "--lcm-url", url_,
        "--status-period-ms",        "20"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    auto p = std::make_unique<ChildProcess>(argv, dir_ + log);
    EXPECT_TRUE(p->started());
    return p;
  }

  std::unique_ptr<ChildProcess> StartClient(int c, int batch_rows, const std::string& url = "",
                                            const std::vector<std::string>& extra = {}) {
    std::vector<std::string> argv{Bin("bin/reward_client"), "--model", "hopper", "--obs", Path("obs", c),
                                  "--act", Path("act", c), "--out", Path("out", c), "--batch-rows",
                                  std::to_string(batch_rows), "--lcm-url", url.empty() ? url_ : url,
                                  "--max-in-flight", "2", "--retry-ms", "100", "--deadline-ms", "30000"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return std::make_unique<ChildProcess>(argv, dir_ + "client" + std::to_string(c) + ".log");
  }

  static std::string Log(const ChildProcess& p) {
    std::ifstream in(p.log_path());
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }

  void ExpectExactOutputsOf(int c) {
    const RowMatrix got = ReadNpy(Path("out", c));
    ASSERT_EQ(got.rows(), 1000);
    for (Eigen::Index i = 0; i < got.rows(); ++i)
      for (int j = 0; j < 2; ++j) ASSERT_EQ(got(i, j), expected_[c](i, j)) << "client " << c << " row " << i;
  }
  // the retries the clients' closing lines report ("..., N retries, ..."); -1 when a line is missing
  static int TotalRetries(const std::vector<std::unique_ptr<ChildProcess>>& clients) {
    int retries = 0;
    for (const auto& client : clients) {
      const std::string log = Log(*client);
      const auto at = log.find(" retries");
      if (at == std::string::npos) return -1;
      retries += std::stoi(log.substr(log.rfind(' ', at - 1) + 1));
    }
    return retries;
  }
  void ExpectExactOutputs() {
    for (int c = 0; c < kClients; ++c) ExpectExactOutputsOf(c);
  }

  static constexpr int kClients = 3;
  static inline int next_port_offset_ = 0;
  int port_ = 0;
  std::string url_, reply_url_, dir_, model_path_;
  std::unique_ptr<RewardModel> model_;
  std::vector<RowMatrix> expected_;
};

TEST_F(RewardServerUdpTest, SeveralClientProcessesGetExactlyTheOfflineScores) {
  StatusWatcher status(reply_url_);
  auto server = StartServer("server.log");
  ASSERT_TRUE(status.WaitFor([](const auto& s) { return s.num_models == 1; }, 10s)) << Log(*server);
  std::vector<std::unique_ptr<ChildProcess>> clients;
  for (int c = 0; c < kClients; ++c) clients.push_back(StartClient(c, 137 + 100 * c));
  for (int c = 0; c < kClients; ++c) ASSERT_EQ(clients[c]->Wait(60s), 0) << Log(*clients[c]);
  ExpectExactOutputs();
  server->Signal(SIGTERM);
  EXPECT_EQ(server->Wait(10s), 0) << Log(*server);
  EXPECT_NE(Log(*server).find("event=stop"), std::string::npos);
}

// the request socket read through LCM's receive thread instead of the dispatch thread's own
// recvmmsg (the default): the same replies, bit for bit
TEST_F(RewardServerUdpTest, TheLcmRequestReceiverGivesExactlyTheOfflineScoresToo) {
  StatusWatcher status(reply_url_);
  auto server = StartServer("server.log", {"--request-receiver", "lcm"});
  ASSERT_TRUE(status.WaitFor([](const auto& s) { return s.num_models == 1; }, 10s)) << Log(*server);
  auto first = StartClient(0, 137);
  auto second = StartClient(1, 237);
  ASSERT_EQ(first->Wait(60s), 0) << Log(*first);
  ASSERT_EQ(second->Wait(60s), 0) << Log(*second);
  ExpectExactOutputsOf(0);
  ExpectExactOutputsOf(1);
  server->Signal(SIGTERM);
  EXPECT_EQ(server->Wait(10s), 0) << Log(*server);
}

// --float32-rows: half the request bytes; each client's output is the offline scores of its rows
// rounded to float32, bit for bit, and close to those of the float64 rows
TEST_F(RewardServerUdpTest, Float32RowsGetExactlyTheOfflineScoresOfTheRoundedRows) {
  StatusWatcher status(reply_url_);
  auto server = StartServer("server.log");
  ASSERT_TRUE(status.WaitFor([](const auto& s) { return s.num_models == 1; }, 10s)) << Log(*server);
  std::vector<std::unique_ptr<ChildProcess>> clients;
  for (int c = 0; c < kClients; ++c) clients.push_back(StartClient(c, 137 + 100 * c, "", {"--float32-rows"}));
  for (int c = 0; c < kClients; ++c) ASSERT_EQ(clients[c]->Wait(60s), 0) << Log(*clients[c]);
  for (int c = 0; c < kClients; ++c) {
    const RowMatrix rows = ConcatRows(ReadNpy(Path("obs", c)), ReadNpy(Path("act", c)));
    Vector omega, reward;
    model_->Score(rows.cast<float>().cast<double>(), &omega, &reward);
    const RowMatrix got = ReadNpy(Path("out", c));
    ASSERT_EQ(got.rows(), 1000);
    for (Eigen::Index i = 0; i < got.rows(); ++i) {
      ASSERT_EQ(got(i, 0), omega[i]) << "client " << c << " row " << i;
      ASSERT_EQ(got(i, 1), reward[i]) << "client " << c << " row " << i;
      ASSERT_NEAR(got(i, 1), expected_[c](i, 1), 1e-4 * expected_[c](i, 1) + 1e-12) << "client " << c << " row " << i;
    }
  }
  server->Signal(SIGTERM);
  EXPECT_EQ(server->Wait(10s), 0) << Log(*server);
}

TEST_F(RewardServerUdpTest, ClientsRideOutAServerKilledAndRestartedMidRun) {
  StatusWatcher status(reply_url_);
  // the first server holds every request 20 ms for company: 50 requests per client, 2 in flight,
  // take at least half a second, so the kill lands mid-run however fast the machine
  auto server = StartServer("server1.log", {"--batch-delay-us", "20000"});
  ASSERT_TRUE(status.WaitFor([](const auto& s) { return s.num_models == 1; }, 10s)) << Log(*server);
  std::vector<std::unique_ptr<ChildProcess>> clients;
  for (int c = 0; c < kClients; ++c) clients.push_back(StartClient(c, 20));
  evblcm::server_status before;
  ASSERT_TRUE(status.WaitFor([](const auto& s) { return s.requests >= 10; }, 20s, &before)) << Log(*server);
  server->Signal(SIGKILL);
  ASSERT_EQ(server->Wait(5s), 128 + SIGKILL);
  std::this_thread::sleep_for(300ms);  // requests sent now are lost: only retries recover them
  server = StartServer("server2.log");
  for (int c = 0; c < kClients; ++c) ASSERT_EQ(clients[c]->Wait(60s), 0) << Log(*clients[c]);
  ExpectExactOutputs();
  // the second server answered part of the run, and the clients had to retry
  evblcm::server_status after;
  ASSERT_TRUE(status.WaitFor(
      [&](const auto& s) { return s.server_id != before.server_id && s.replies_ok > 0; }, 5s, &after));
  EXPECT_LT(after.replies_ok, 3 * 50);
  EXPECT_GT(TotalRetries(clients), 0);
  server->Signal(SIGTERM);
  EXPECT_EQ(server->Wait(10s), 0) << Log(*server);
}

// a user's URL without recv_buf_size (docs/security.md's LAN form): both ends add the default
// buffer, the server says what the kernel granted, and every row still comes back exact through a
// server killed and restarted mid-run
TEST_F(RewardServerUdpTest, AUserUrlWithoutABufferSizeGetsEveryRowThroughARestart) {
  const std::string bare = "udpm://239.255.76.67:" + std::to_string(port_) + "?ttl=0";
  StatusWatcher status(reply_url_);  // the same ports: the defaults change no port
  auto start = [&](const std::string& log, std::vector<std::string> extra) {
    std::vector<std::string> argv{Bin("bin/reward_server"), "--model", "hopper=" + model_path_, "--lcm-url", bare,
                                  "--status-period-ms", "20"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return std::make_unique<ChildProcess>(argv, dir_ + log);
  };
  auto server = start("server1.log", {"--batch-delay-us", "20000"});
  evblcm::server_status first;
  // the buffer the kernel granted (measured once the server runs), in the status and the start-up
  // log (with a warning when short)
  ASSERT_TRUE(status.WaitFor([](const auto& s) { return s.num_models == 1 && s.recv_buf_bytes > 0; }, 10s, &first))
      << Log(*server);
  EXPECT_GT(first.recv_buf_bytes, 212992) << Log(*server);
  EXPECT_GT(first.max_request_bytes, 0);
  EXPECT_EQ(first.protocol_version, 5);
  const std::string log1 = Log(*server);
  EXPECT_NE(log1.find("event=receive_buffer so_rcvbuf=" + std::to_string(first.recv_buf_bytes)), std::string::npos)
      << log1;
  if (first.recv_buf_bytes < 2 * protocol::kDefaultRecvBufBytes) {
    EXPECT_NE(log1.find("net.core.rmem_max"), std::string::npos) << "a short buffer must be named: " << log1;
  }
  std::vector<std::unique_ptr<ChildProcess>> clients;
  for (int c = 0; c < kClients; ++c) clients.push_back(StartClient(c, 250, bare));
  ASSERT_TRUE(status.WaitFor([](const auto& s) { return s.requests >= 3; }, 20s)) << Log(*server);
  server->Signal(SIGKILL);
  ASSERT_EQ(server->Wait(5s), 128 + SIGKILL);
  std::this_thread::sleep_for(300ms);
  server = start("server2.log", {});
  for (int c = 0; c < kClients; ++c) ASSERT_EQ(clients[c]->Wait(60s), 0) << Log(*clients[c]);
  ExpectExactOutputs();
  server->Signal(SIGTERM);
  EXPECT_EQ(server->Wait(10s), 0) << Log(*server);
}

// a greedy bulk client (reward_load, 4096-row requests, 8 in flight) beside a polite one sending
// 64-row requests: the polite client gets exact scores, is never refused, and the status lists both
TEST_F(RewardServerUdpTest, APoliteClientBesideAGreedyOneIsServedExactlyAndNeverRefused) {
  StatusWatcher status(reply_url_);
  auto server = StartServer("server.log");
  ASSERT_TRUE(status.WaitFor([](const auto& s) { return s.num_models == 1; }, 10s)) << Log(*server);
  ChildProcess greedy({Bin("bin/reward_load"), "--model", "hopper", "--obs", Path("obs", 1), "--act", Path("act", 1),
                       "--batch-rows", "4096", "--concurrency", "8", "--lcm-url", url_, "--seconds", "3",
                       "--client-id", "greedy-load", "--json"},
                      dir_ + "greedy.log");
  ASSERT_TRUE(status.WaitFor([](const auto& s) { return s.rows >= 4096; }, 20s)) << Log(*server);
  auto polite = std::make_unique<ChildProcess>(
      std::vector<std::string>{Bin("bin/reward_client"), "--model", "hopper", "--obs", Path("obs", 0), "--act",
                               Path("act", 0), "--out", Path("out", 0), "--batch-rows", "64", "--lcm-url", url_,
                               "--max-in-flight", "1", "--client-id", "polite-client", "--deadline-ms", "30000"},
      dir_ + "polite.log");
  ASSERT_EQ(polite->Wait(60s), 0) << Log(*polite);
  ExpectExactOutputsOf(0);
  EXPECT_EQ(greedy.Wait(60s), 0) << Log(greedy);
  evblcm::server_status s;
  ASSERT_TRUE(status.WaitFor(
      [](const auto& st) {
        int found = 0;
        for (const auto& t : st.tenants) found += t.name == "polite-client" || t.name == "greedy-load";
        return found == 2;
      },
      10s, &s));
  for (const auto& t : s.tenants) {
    if (t.name != "polite-client") continue;
    // 1000 rows in 16 requests of 64; a resend arriving after its reply went out is scored again
    // (a slow build's timer fires sooner than the reply arrives), so at least that many
    EXPECT_GE(t.requests, 16);
    EXPECT_GE(t.rows, 1000);
    EXPECT_EQ(t.rejected, 0);
    EXPECT_EQ(t.deadline_expired, 0);
  }
  server->Signal(SIGTERM);
  EXPECT_EQ(server->Wait(10s), 0) << Log(*server);
}

// reward_status --health for systemd and container checks: 0 ready, 1 not (the model missing), 3
// silent; a keyed server's status is sealed, so only the key opens it
TEST_F(RewardServerUdpTest, TheHealthCheckSaysReadyNotReadyOrSilent) {
  const std::string key = dir_ + "evb.key";
  {
    std::ofstream k(key);
    k << "0123456789abcdef0123456789abcdef\n";
  }
  ASSERT_EQ(::chmod(key.c_str(), 0600), 0);  // a key file must be private
  StatusWatcher status(reply_url_);
  auto server = StartServer("server.log", {"--auth-key-file", key});
  const auto health = [&](std::vector<std::string> extra, const std::string& log) {
    std::vector<std::string> argv{Bin("bin/reward_status"), "--health", "--lcm-url", url_};
    argv.insert(argv.end(), extra.begin(), extra.end());
    ChildProcess p(argv, dir_ + log);
    const int code = p.Wait(30s);
    return std::make_pair(code, Log(p));
  };
  const auto [ready, ready_log] = health({"--auth-key-file", key, "--timeout-ms", "5000"}, "h1.log");
  EXPECT_EQ(ready, 0) << ready_log << Log(*server);
  EXPECT_NE(ready_log.find(" ready"), std::string::npos) << ready_log;
  const auto [missing, missing_log] = health({"--auth-key-file", key, "--model", "cheetah"}, "h2.log");
  EXPECT_EQ(missing, 1) << missing_log;
  EXPECT_NE(missing_log.find("holds no model 'cheetah'"), std::string::npos) << missing_log;
  // without the key the status is refused, and the message says why
  const auto [keyless, keyless_log] = health({}, "h3.log");
  EXPECT_EQ(keyless, 3) << keyless_log;
  EXPECT_NE(keyless_log.find("sealed_but_no_key"), std::string::npos) << keyless_log;
  server->Signal(SIGTERM);
  EXPECT_EQ(server->Wait(10s), 0) << Log(*server);
  const auto [gone, gone_log] = health({"--auth-key-file", key, "--timeout-ms", "500"}, "h4.log");
  EXPECT_EQ(gone, 3) << gone_log;
}

// counts the messages of each reply channel arriving on one URL
class ReplyChannelCounter {
 public:
  explicit ReplyChannelCounter(const std::string& url) : lcm_(url) {
    if (!lcm_.good()) return;
    lcm_.subscribeFunction(std::string(protocol::kDefaultReplyPrefix) + ".*", &ReplyChannelCounter::Handle, this);
    pump_ = std::thread([this] {
      while (running_) lcm_.handleTimeout(20);
    });
  }
  ~ReplyChannelCounter() {
    running_ = false;
    if (pump_.joinable()) pump_.join();
  }
  bool good() { return lcm_.good(); }
  std::map<std::string, int> counts() {
    std::lock_guard<std::mutex> lock(mutex_);
    return counts_;
  }

 private:
  static void Handle(const lcm::ReceiveBuffer*, const std::string& channel, ReplyChannelCounter* me) {
    std::lock_guard<std::mutex> lock(me->mutex_);
    ++me->counts_[channel];
  }
  lcm::LCM lcm_;
  std::mutex mutex_;
  std::map<std::string, int> counts_;
  std::atomic<bool> running_{true};
  std::thread pump_;
};

// reply ports: a client on a port of its own receives its replies there and nobody else's, and
// nothing of theirs goes on the shared reply URL; the scores are reward_score's bit for bit
TEST_F(RewardServerUdpTest, EachClientsRepliesArriveOnlyOnItsOwnPort) {
  StatusWatcher status(reply_url_);
  auto server = StartServer("server.log");
  ASSERT_TRUE(status.WaitFor([](const auto& s) { return s.num_models == 1; }, 10s)) << Log(*server);
  const int own_port = protocol::FreeUdpPort();
  ReplyChannelCounter on_own_port(protocol::UrlWithPortOffset(reply_url_, own_port - protocol::UdpmPort(reply_url_)));
  ReplyChannelCounter on_shared(reply_url_);
  ASSERT_TRUE(on_own_port.good() && on_shared.good());
  auto a = StartClient(0, 100, "", {"--client-id", "port-a", "--reply-port", std::to_string(own_port)});
  auto b = StartClient(1, 100, "", {"--client-id", "port-b"});  // a free port of its own
  ASSERT_EQ(a->Wait(60s), 0) << Log(*a);
  ASSERT_EQ(b->Wait(60s), 0) << Log(*b);
  ExpectExactOutputsOf(0);
  ExpectExactOutputsOf(1);
  std::this_thread::sleep_for(100ms);  // the counters' pumps catch up
  const auto own = on_own_port.counts();
  const std::string a_channel = std::string(protocol::kDefaultReplyPrefix) + "port-a";
  ASSERT_EQ(own.size(), 1u) << "another client's replies reached a's port";
  EXPECT_GE(own.at(a_channel), 10);  // 1000 rows in 100-row requests
  EXPECT_TRUE(on_shared.counts().empty()) << "a reply went on the shared URL: " << on_shared.counts().begin()->first;
  server->Signal(SIGTERM);
  EXPECT_EQ(server->Wait(10s), 0) << Log(*server);
}

// reply groups (protocol version 4): a client naming its host's group gets its replies there,
// none on the shared reply URL, reward_score's scores bit for bit (which group reached which host
// is netns_shards_test's; on one host Linux delivers every joined group to every socket of a port)
TEST_F(RewardServerUdpTest, AClientOnItsHostsReplyGroupGetsExactlyTheOfflineScores) {
  StatusWatcher status(reply_url_);
  auto server = StartServer("server.log");
  ASSERT_TRUE(status.WaitFor([](const auto& s) { return s.num_models == 1 && s.protocol_version >= 4; }, 10s))
      << Log(*server);
  ReplyChannelCounter on_shared(reply_url_);
  ASSERT_TRUE(on_shared.good());
  auto a = StartClient(0, 100, "", {"--client-id", "group-a", "--reply-group", "239.255.77.41"});
  ASSERT_EQ(a->Wait(60s), 0) << Log(*a);
  ExpectExactOutputsOf(0);
  std::this_thread::sleep_for(100ms);
  EXPECT_TRUE(on_shared.counts().empty()) << "a reply went on the shared URL: " << on_shared.counts().begin()->first;
  // a group without a port of its own is refused by the client, by name
  auto bad = StartClient(1, 100, "", {"--reply-group", "239.255.77.41", "--reply-port", "0"});
  EXPECT_NE(bad->Wait(30s), 0);
  EXPECT_NE(Log(*bad).find("--reply-group 239.255.77.41 needs a reply port"), std::string::npos) << Log(*bad);
  server->Signal(SIGTERM);
  EXPECT_EQ(server->Wait(10s), 0) << Log(*server);
}

TEST_F(RewardServerUdpTest, ClientsRideOutAPausedServer) {
  StatusWatcher status(reply_url_);
  auto server = StartServer("server.log", {"--batch-delay-us", "20000"});
  ASSERT_TRUE(status.WaitFor([](const auto& s) { return s.num_models == 1; }, 10s)) << Log(*server);
  std::vector<std::unique_ptr<ChildProcess>> clients;
  for (int c = 0; c < kClients; ++c) clients.push_back(StartClient(c, 20));
  ASSERT_TRUE(status.WaitFor([](const auto& s) { return s.requests >= 10; }, 20s)) << Log(*server);
  // SIGSTOP for a second: the clients time out, resend, and the server answers once it runs again
  server->Signal(SIGSTOP);
  std::this_thread::sleep_for(1s);
  server->Signal(SIGCONT);
  for (int c = 0; c < kClients; ++c) ASSERT_EQ(clients[c]->Wait(60s), 0) << Log(*clients[c]);
  ExpectExactOutputs();
  EXPECT_GT(TotalRetries(clients), 0);
  server->Signal(SIGTERM);
  EXPECT_EQ(server->Wait(10s), 0) << Log(*server);
}

// the bytes queued in the receive queues of the host's UDP sockets bound to port (/proc/net/udp's
// rx_queue); -1 when the table cannot be read
long QueuedUdpBytes(int port) {
  std::ifstream in("/proc/net/udp");
  if (!in) return -1;
  std::string line;
  std::getline(in, line);  // the header
  long total = 0;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    std::string slot, local, remote, state, queues;
    fields >> slot >> local >> remote >> state >> queues;
    const auto colon = local.find(':'), queue_colon = queues.find(':');
    if (colon == std::string::npos || queue_colon == std::string::npos) continue;
    if (std::stol(local.substr(colon + 1), nullptr, 16) == port)
      total += std::stol(queues.substr(queue_colon + 1), nullptr, 16);
  }
  return total;
}

// a request that waited in the server's socket while the server could not read (SIGSTOP) counts
// that wait in its server latency (from the kernel's receipt time, not from the read): the one
// request of 1000 rows, seen queued in the stopped server's socket and left there 500 ms more, is
// answered with a server latency of at least that
TEST_F(RewardServerUdpTest, ServerLatencyCountsFromTheRequestsArrivalInTheSocket) {
  if (QueuedUdpBytes(port_) < 0) GTEST_SKIP() << "no /proc/net/udp here to see the request queued";
  StatusWatcher status(reply_url_);
  auto server = StartServer("server.log");
  ASSERT_TRUE(status.WaitFor([](const auto& s) { return s.num_models == 1; }, 10s)) << Log(*server);
  server->Signal(SIGSTOP);
  // one request, not retried while the server is stopped
  auto client = std::make_unique<ChildProcess>(
      std::vector<std::string>{Bin("bin/reward_client"), "--model", "hopper", "--obs", Path("obs", 0),
                               "--act", Path("act", 0), "--out", Path("out", 0), "--batch-rows", "1000",
                               "--lcm-url", url_, "--retry-ms", "20000", "--deadline-ms", "60000"},
      dir_ + "client0.log");
  const auto give_up = std::chrono::steady_clock::now() + 20s;
  while (QueuedUdpBytes(port_) <= 0 && std::chrono::steady_clock::now() < give_up)
    std::this_thread::sleep_for(5ms);
  const bool queued = QueuedUdpBytes(port_) > 0;
  std::this_thread::sleep_for(500ms);
  server->Signal(SIGCONT);
  ASSERT_TRUE(queued) << "the request never reached the server's socket";
  ASSERT_EQ(client->Wait(60s), 0) << Log(*client);
  ExpectExactOutputsOf(0);
  evblcm::server_status s{};
  // the reply is counted before its latency is recorded: a status may fall between the two
  ASSERT_TRUE(
      status.WaitFor([](const auto& st) { return st.replies_ok == 1 && st.latency_max_us > 0; }, 10s, &s))
      << Log(*server);
  EXPECT_GE(s.latency_max_us, 500000) << "the request's wait in the socket is not counted";
  EXPECT_EQ(s.duplicate_requests, 0);
  server->Signal(SIGTERM);
  EXPECT_EQ(server->Wait(10s), 0) << Log(*server);
}

// the client's own side of a reply's latency (ScoreResult::reply_wait_us, from the kernel's
// receipt in the client's reply port to the read): a reply that arrived while the client's reply
// thread was busy in another request's callback (500 ms) waited there most of that time; with
// the thread free the wait is small and within the latency; a reply read through the shared
// reply URL (no port of its own) has none to report
TEST_F(RewardServerUdpTest, AReplysWaitInTheClientsPortIsMeasured) {
  StatusWatcher status(reply_url_);
  auto server = StartServer("server.log");
  ASSERT_TRUE(status.WaitFor([](const auto& s) { return s.num_models == 1; }, 10s)) << Log(*server);
  const auto e = testing_support::LoadExpert("Hopper", 20);
  const RowMatrix obs = e.obs.topRows(8), act = e.act.topRows(8);
  client::ClientConfig config;
  config.lcm_url = url_;
  config.client_id = "wait-test";
  client::RewardClient on_port(config);
  ASSERT_GT(on_port.reply_port(), 0);
  const client::ScoreResult free_thread = on_port.Score("hopper", obs, act);
  ASSERT_TRUE(free_thread.ok()) << free_thread.error;
  EXPECT_GE(free_thread.reply_wait_us, 0.0);
  EXPECT_LE(free_thread.reply_wait_us, free_thread.latency_us);

  std::promise<void> in_callback;
  std::promise<client::ScoreResult> first;
  on_port.ScoreAsync("hopper", obs, act, [&](client::ScoreResult r) {
    in_callback.set_value();
    std::this_thread::sleep_for(500ms);  // the reply thread busy: the next reply waits in the port
    first.set_value(std::move(r));
  });
  in_callback.get_future().wait();
  const client::ScoreResult waited = on_port.Score("hopper", obs, act);
  ASSERT_TRUE(first.get_future().get().ok());
  ASSERT_TRUE(waited.ok()) << waited.error;
  EXPECT_GE(waited.reply_wait_us, 200000.0) << "the reply's wait in the client's port is not measured";
  EXPECT_LE(waited.reply_wait_us, waited.latency_us);

  config.client_id = "wait-test-shared";
  config.reply_port = 0;  // the shared reply URL, read through LCM
  client::RewardClient shared(config);
  const client::ScoreResult through_lcm = shared.Score("hopper", obs, act);
  ASSERT_TRUE(through_lcm.ok()) << through_lcm.error;
  EXPECT_EQ(through_lcm.reply_wait_us, -1.0);
  server->Signal(SIGTERM);
  EXPECT_EQ(server->Wait(10s), 0) << Log(*server);
}

TEST_F(RewardServerUdpTest, ClientsGetExactScoresThroughALossyDuplicatingReorderingRelay) {
  // the clients talk to the relay's side of the quartet, the server listens on its own pair; the
  // relay forwards the reply URL, so the clients take their replies there (--reply-port 0), not
  // on ports of their own the server would reach past the relay
  const int client_port = port_ ^ 2;
  const std::string client_url =
      "udpm://239.255.76.67:" + std::to_string(client_port) + "?ttl=0&recv_buf_size=4194304";
  StatusWatcher status(reply_url_);
  auto server = StartServer("server.log");
  ASSERT_TRUE(status.WaitFor([](const auto& s) { return s.num_models == 1; }, 10s)) << Log(*server);
  ChildProcess relay({Bin("bin/fault_relay"), "--client-url", client_url, "--server-url", url_, "--drop",
                      "0.2", "--duplicate", "0.2", "--delay-ms", "0:20", "--seed", "7"},
                     dir_ + "relay.log");
  ASSERT_TRUE(relay.started());
  std::vector<std::unique_ptr<ChildProcess>> clients;
  for (int c = 0; c < kClients; ++c) clients.push_back(StartClient(c, 50, client_url, {"--reply-port", "0"}));
  for (int c = 0; c < kClients; ++c) ASSERT_EQ(clients[c]->Wait(60s), 0) << Log(*clients[c]);
  ExpectExactOutputs();
  relay.Signal(SIGTERM);
  ASSERT_EQ(relay.Wait(10s), 0) << Log(relay);
  // the relay did drop, duplicate and reorder in both directions
  const std::string log = Log(relay);
  for (const std::string direction : {"requests", "replies"}) {
    const auto at = log.find("fault_relay: " + direction + ": received ");
    ASSERT_NE(at, std::string::npos) << log;
    const std::string line = log.substr(at, log.find('\n', at) - at);
    auto count = [&](const std::string& what) {
      const auto k = line.find(what + " ");
      return k == std::string::npos ? -1 : std::stoi(line.substr(k + what.size() + 1));
    };
    EXPECT_GT(count("dropped"), 0) << line;
    EXPECT_GT(count("duplicated"), 0) << line;
    EXPECT_GT(count("reordered"), 0) << line;
  }
  server->Signal(SIGTERM);
  EXPECT_EQ(server->Wait(10s), 0) << Log(*server);
}

// a number after "key": in reward_load's one-line JSON; NaN when the key is missing
double JsonNumber(const std::string& json, const std::string& key) {
  const auto at = json.find("\"" + key + "\": ");
  if (at == std::string::npos) return std::nan("");
  return std::stod(json.substr(at + key.size() + 4));
}

TEST_F(RewardServerUdpTest, RewardLoadSpawnsClientProcessesAndAccountsForEveryRequest) {
  StatusWatcher status(reply_url_);
  auto server = StartServer("server.log");
  ASSERT_TRUE(status.WaitFor([](const auto& s) { return s.num_models == 1; }, 10s)) << Log(*server);
  const std::vector<std::string> common{Bin("bin/reward_load"),
                                        "--model",
                                        "hopper",
                                        "--obs",
                                        Path("obs", 0),
                                        "--act",
                                        Path("act", 0),
                                        "--batch-rows",
                                        "32",
                                        "--lcm-url",
                                        url_,
                                        "--seconds",
                                        "1",
                                        "--warmup-ms",
                                        "100",
                                        "--json",
                                        "--self",
                                        Bin("bin/reward_load")};
  // closed loop: 3 processes x 2 in flight
  std::vector<std::string> closed = common;
  closed.insert(closed.end(), {"--processes", "3", "--concurrency", "2"});
  ChildProcess load(closed, dir_ + "load_closed.log");
  ASSERT_EQ(load.Wait(60s), 0) << Log(load);
  const std::string j = Log(load);
  EXPECT_EQ(JsonNumber(j, "processes"), 3) << j;
  const double requests = JsonNumber(j, "requests");
  EXPECT_GT(requests, 0) << j;
  EXPECT_EQ(JsonNumber(j, "rows"), 32 * requests) << j;
  EXPECT_EQ(JsonNumber(j, "lost"), 0) << j;
  EXPECT_EQ(JsonNumber(j, "failures"), 0) << j;
  EXPECT_LE(JsonNumber(j, "queue_p50_ms") + JsonNumber(j, "compute_p50_ms"), JsonNumber(j, "latency_max_ms"))
      << j;
  // every counted request was answered by this server (warm-up requests come on top)
  evblcm::server_status s;
  ASSERT_TRUE(status.WaitFor([&](const auto& st) { return st.replies_ok >= requests; }, 10s, &s))
      << "server answered fewer than the " << requests << " requests counted";
  // open loop at 40 requests/s over 2 processes: the schedule is never exceeded
  std::vector<std::string> open = common;
  open.insert(open.end(), {"--processes", "2", "--concurrency", "2", "--rate", "40"});
  ChildProcess paced(open, dir_ + "load_open.log");
  ASSERT_EQ(paced.Wait(60s), 0) << Log(paced);
  const std::string p = Log(paced);
  EXPECT_EQ(JsonNumber(p, "offered_requests_per_s"), 40) << p;
  EXPECT_EQ(JsonNumber(p, "open_loop"), 1) << p;
  EXPECT_LE(JsonNumber(p, "requests"), 40 * 1 + 2) << p;  // 1 s counted, one slot of slack per process
  EXPECT_GT(JsonNumber(p, "requests"), 0) << p;
  server->Signal(SIGTERM);
  EXPECT_EQ(server->Wait(10s), 0) << Log(*server);
}

TEST_F(RewardServerUdpTest, RewardLoadRefusesBadOptionsByName) {
  for (const auto& [option, value] : std::vector<std::pair<std::string, std::string>>{
           {"--processes", "0"}, {"--processes", "65"}, {"--rate", "-1"}, {"--concurrency", "0"}}) {
    ChildProcess load({Bin("bin/reward_load"), "--model", "hopper", "--obs", Path("obs", 0), "--act",
                       Path("act", 0), "--lcm-url", url_, option, value},
                      dir_ + "load_bad.log");
    EXPECT_EQ(load.Wait(30s), 2) << option << " " << value;
    EXPECT_NE(Log(load).find(option), std::string::npos) << Log(load);
  }
}

TEST_F(RewardServerUdpTest, GarbageOnTheServersPortDoesNotStopIt) {
  StatusWatcher status(reply_url_);
  auto server = StartServer("server.log", {"--metrics-port", "0"});
  ASSERT_TRUE(status.WaitFor([](const auto& s) { return s.num_models == 1; }, 10s)) << Log(*server);
  {
    lcm::LCM lcm(url_);
    ASSERT_TRUE(lcm.good());
    std::mt19937_64 rng(5);
    std::vector<uint8_t> junk(3000);
    for (auto& b : junk) b = static_cast<uint8_t>(rng());
    // random bytes of many lengths on the request channel and on other channels of the port
    for (size_t n : {size_t{0}, size_t{1}, size_t{7}, size_t{8}, size_t{100}, size_t{3000}}) {
      lcm.publish(protocol::kDefaultRequestChannel, junk.data(), static_cast<unsigned>(n));
      lcm.publish("SOMETHING_ELSE", junk.data(), static_cast<unsigned>(n));
    }
    // messages of the wrong type, and a real request cut short or with a lying length field
    evblcm::reward_reply reply{};
    lcm.publish(protocol::kDefaultRequestChannel, &reply);
    evblcm::server_status st{};
    lcm.publish(protocol::kDefaultRequestChannel, &st);
    evblcm::reward_request r{};
    r.client_id = "intruder";
    r.model = "hopper";
    r.rows = 1;
    r.obs_dim = 11;
    r.act_dim = 3;
    r.obs.assign(11, 0.0);
    r.act.assign(3, 0.0);
    r.obs_len = 11;
    r.act_len = 3;
    std::vector<uint8_t> bytes(static_cast<size_t>(r.getEncodedSize()));
    r.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
    lcm.publish(protocol::kDefaultRequestChannel, bytes.data(), static_cast<unsigned>(bytes.size() - 9));
    // a lying obs_len (0x4000000b): patched into the big-endian bytes by hand
    std::vector<uint8_t> patched = bytes;
    const size_t obs_len_at = 8 + 8 + (4 + r.client_id.size() + 1) + 8 + 4 + (4 + r.model.size() + 1) + 12;
    patched[obs_len_at] = 0x40;
    lcm.publish(protocol::kDefaultRequestChannel, patched.data(), static_cast<unsigned>(patched.size()));
  }
  {
    // raw UDP datagrams that are not LCM at all, to the request port
    const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
    ASSERT_GE(fd, 0);
    unsigned char ttl = 0, loop = 1;
    setsockopt(fd, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, sizeof ttl);
    setsockopt(fd, IPPROTO_IP, IP_MULTICAST_LOOP, &loop, sizeof loop);
    sockaddr_in to{};
    to.sin_family = AF_INET;
    to.sin_port = htons(static_cast<uint16_t>(port_));
    inet_pton(AF_INET, "239.255.76.67", &to.sin_addr);
    const char* datagrams[] = {"", "x", "LC02 not really", "\x4c\x43\x30\x32\xff\xff\xff\xff"};
    for (const char* d : datagrams)
      ::sendto(fd, d, std::strlen(d), 0, reinterpret_cast<const sockaddr*>(&to), sizeof to);
    ::close(fd);
  }
  // the server is alive, counted the junk, and still scores exactly
  ASSERT_TRUE(status.WaitFor([](const auto& s) { return s.decode_errors >= 6; }, 10s)) << Log(*server);
  ASSERT_TRUE(server->running()) << Log(*server);
  // the raw datagrams that are not LCM's never reached the decoder: the direct receiver counted
  // them in /metrics (at least the three that are not empty)
  // (the endpoint starts after the first status: wait for its line)
  std::string log = Log(*server);
  for (int tries = 0; tries < 400 && log.find("event=metrics url=") == std::string::npos; ++tries) {
    std::this_thread::sleep_for(50ms);
    log = Log(*server);
  }
  const auto at = log.find("event=metrics url=http://127.0.0.1:");
  ASSERT_NE(at, std::string::npos) << log;
  const int metrics_port = std::stoi(log.substr(at + std::strlen("event=metrics url=http://127.0.0.1:")));
  double malformed = -1;
  for (int tries = 0; tries < 100 && malformed < 3; ++tries) {
    const std::string text = testing_support::HttpGet(metrics_port, "/metrics");
    const std::string name = "\nevb_receiver_malformed_datagrams_total ";
    const auto m = text.find(name);
    if (m != std::string::npos) malformed = std::stod(text.substr(m + name.size()));
    if (malformed < 3) std::this_thread::sleep_for(50ms);
  }
  EXPECT_GE(malformed, 3) << "the direct receiver's malformed datagrams are not in /metrics";
  auto client = StartClient(0, 500);
  ASSERT_EQ(client->Wait(60s), 0) << Log(*client);
  ExpectExactOutputsOf(0);
  server->Signal(SIGTERM);
  EXPECT_EQ(server->Wait(10s), 0) << Log(*server);
}

TEST_F(RewardServerUdpTest, SighupReloadsAndKeepsTheOldModelOnABadFile) {
  StatusWatcher status(reply_url_);
  auto server = StartServer("server.log");
  evblcm::server_status first;
  ASSERT_TRUE(status.WaitFor([](const auto& s) { return s.num_models == 1; }, 10s, &first)) << Log(*server);
  const double old_tau = first.models[0].tau;
  // a corrupt file: the reload fails, the old model keeps serving
  const std::string good = model_path_ + ".good";
  ASSERT_EQ(std::rename(model_path_.c_str(), good.c_str()), 0);
  { std::ofstream(model_path_) << "not a model"; }
  server->Signal(SIGHUP);
  for (int spin = 0; spin < 400 && Log(*server).find("event=reload") == std::string::npos; ++spin)
    std::this_thread::sleep_for(5ms);
  EXPECT_NE(Log(*server).find("kept its previous version"), std::string::npos) << Log(*server);
  auto client = StartClient(0, 500);
  ASSERT_EQ(client->Wait(60s), 0) << Log(*client);
  ExpectExactOutputsOf(0);
  // a new valid model with another tau: reloaded, counted
  const auto e = testing_support::LoadExpert("Hopper", 1000);
  FitConfig fit;
  fit.traj_len = 500;
  fit.options.Set("features", "64");
  fit.tau_rule = TauRule::kFixed;
  fit.tau = 2 * old_tau;
  SaveModel(model_path_, FitRewardModel(e.obs, e.act, fit));
  server->Signal(SIGHUP);
  evblcm::server_status reloaded;
  ASSERT_TRUE(status.WaitFor([](const auto& s) { return s.num_models == 1 && s.models[0].loads == 2; }, 10s,
                             &reloaded))
      << Log(*server);
  EXPECT_DOUBLE_EQ(reloaded.models[0].tau, 2 * old_tau);
  ASSERT_TRUE(server->running());
  server->Signal(SIGTERM);
  EXPECT_EQ(server->Wait(10s), 0) << Log(*server);
}

}  // namespace
}  // namespace evb

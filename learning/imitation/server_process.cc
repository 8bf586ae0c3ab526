#include "learning/imitation/server_process.h"

#include <lcm/lcm-cpp.hpp>
#include <random>

#include "core/base/check.h"
#include "protocol/endpoints.h"
#include "learning/learner/server_check.h"

namespace evb::imitation {

namespace {

constexpr int kPortLow = 30000, kPortSlots = 8000;  // ports 30000 .. 61996, quartets (tests stay below)
constexpr int kAttempts = 20;

struct Counter {
  int messages = 0;
  void Handle(const lcm::ReceiveBuffer*, const std::string&) { ++messages; }
};

std::string UrlForPort(int port) {
  return "udpm://239.255.76.67:" + std::to_string(port) + "?ttl=0&recv_buf_size=4194304";
}

}  // namespace

std::string PickQuietUrl(uint64_t salt, std::chrono::milliseconds listen) {
  std::mt19937_64 rng(salt);
  std::string last_error;
  for (int attempt = 0; attempt < kAttempts; ++attempt) {
    const int port = kPortLow + 4 * static_cast<int>(rng() % kPortSlots);
    const std::string url = UrlForPort(port);
    lcm::LCM probe(protocol::ReplyUrlFor(url));
    if (!probe.good()) {
      last_error = protocol::LcmOpenError(protocol::ReplyUrlFor(url));
      continue;
    }
    Counter counter;
    probe.subscribe(".*", &Counter::Handle, &counter);
    const auto until = std::chrono::steady_clock::now() + listen;
    while (counter.messages == 0) {
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(until - std::chrono::steady_clock::now());
      if (left.count() <= 0) break;
      probe.handleTimeout(static_cast<int>(std::max<int64_t>(1, left.count())));
    }
    if (counter.messages == 0) return url;
    last_error = "port " + std::to_string(port) + " is in use";
  }
  EVB_THROW_UNLESS(false, "no quiet LCM port found after " << kAttempts << " tries (last: " << last_error
                                                           << "); pass --lcm-url");
  return {};
}

ServerProcess::ServerProcess(const std::string& server_bin, const std::string& model_name,
                             const std::string& model_path, const std::string& url, int obs_dim, int act_dim,
                             const std::string& log_path, std::chrono::milliseconds timeout,
                             const std::string& auth_key_file) {
  std::vector<std::string> argv{server_bin, "--model", model_name + "=" + model_path, "--lcm-url", url};
  if (!auth_key_file.empty()) {
    argv.push_back("--auth-key-file");
    argv.push_back(auth_key_file);
  }
  process_ = std::make_unique<ChildProcess>(argv, log_path);
  try {
    const evblcm::server_status status = learner::WaitForRewardServer(
        protocol::ReplyUrlFor(url), protocol::kDefaultStatusChannel, model_name, obs_dim, act_dim, timeout,
        auth_key_file.empty() ? nullptr
                              : std::make_shared<const protocol::AuthKey>(protocol::AuthKey::FromFile(auth_key_file)));
    server_id_ = status.server_id;
  } catch (const InputError& e) {
    const bool running = process_->Running();
    const int code = process_->Stop();
    EVB_THROW_UNLESS(false, "reward_server (" << server_bin << ") did not come up on " << url << ": "
                                              << (running ? std::string(e.what())
                                                          : "it exited with code " + std::to_string(code))
                                              << "; see " << log_path);
  }
}

}  // namespace evb::imitation

#pragma once

#include <chrono>
#include <memory>
#include <string>

#include "tools/cli/child_process.h"

namespace evb::imitation {

/// A udpm URL on 239.255.76.67 whose port quartet (requests, replies and status, policy updates,
/// rollout batches) was quiet for `listen`: no message arrived on the reply port, where every
/// reward_server publishes its status each second. Ports are drawn from [30000, 62000) by a
/// generator seeded with salt; up to 20 are tried (InputError when none is quiet). This is how
/// imitate runs started at the same time on one host keep their servers apart.
std::string PickQuietUrl(uint64_t salt, std::chrono::milliseconds listen = std::chrono::milliseconds(1500));

/// A reward_server child process serving one model file, started and awaited: the constructor
/// returns once the server's status names the model with the given widths (InputError otherwise,
/// naming the log). Stopped with SIGTERM (the server drains) by Stop() or the destructor.
class ServerProcess {
 public:
  ServerProcess(const std::string& server_bin, const std::string& model_name, const std::string& model_path,
                const std::string& url, int obs_dim, int act_dim, const std::string& log_path,
                std::chrono::milliseconds timeout = std::chrono::milliseconds(30000),
                const std::string& auth_key_file = "");
  /// The server's exit code (0 after a clean drain).
  int Stop() { return process_->Stop(); }
  bool Running() { return process_->Running(); }
  const std::string& server_id() const { return server_id_; }

 private:
  std::unique_ptr<ChildProcess> process_;
  std::string server_id_;
};

}  // namespace evb::imitation

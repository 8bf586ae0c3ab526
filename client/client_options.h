#pragma once

#include <chrono>
#include <string>

#include "client/reward_client.h"
#include "tools/cli/flags.h"

namespace evb::tools {

/// The connection options every tool that talks to reward_server shares, as parsed: --lcm-url,
/// --reply-lcm-url, --request-channel, --reply-prefix, --client-id, --max-in-flight,
/// --deadline-ms, --retry-ms, --auth-key-file, --auth-window-ms.
struct ClientOptions {
  client::ClientConfig config;  ///< the string and count options land here directly
  long long deadline_ms = 0, retry_ms = 0, auth_window_ms = 0;
  std::string auth_key_file;

  /// The client's configuration: the durations, and the key read from its file. Throws
  /// InputError for a non-positive --auth-window-ms or a bad key file; other values are checked
  /// by RewardClient.
  client::ClientConfig Config() const;
};

/// Adds those options to app (in the help's "Connection" group), filling *options when parsed.
void AddClientOptions(CLI::App& app, ClientOptions* options, int default_in_flight,
                      std::chrono::milliseconds default_deadline);

/// Exit code for a failed score request: 2 when the input was refused (bad request, unknown
/// model, too large, invalid argument), 3 when the server could not be reached in time, 1 else.
int ExitCodeFor(client::ScoreStatus status);

}  // namespace evb::tools

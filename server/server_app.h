#pragma once

#include <ostream>
#include <string>

namespace evb::server {

/// The reward_server program (flags and defaults in docs/server.md): --model NAME=PATH
/// (repeatable), --lcm-url URL (else LCM_DEFAULT_URL, else protocol::kDefaultLcmUrl), channels,
/// limits and batching. Loads every model first and exits 2 naming the bad file; then serves
/// until SIGTERM/SIGINT (drains in-flight requests, exits 0). SIGHUP reloads every model file,
/// keeping the old model where the new file is bad.
int RunRewardServer(int argc, const char* const* argv, std::ostream& out, std::ostream& err);

}  // namespace evb::server

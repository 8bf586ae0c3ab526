#pragma once
// The server's status message as one JSON object: what `reward_status --json` prints and what
// `evb.status()` returns (python/bindings/client_bindings.cc converts this same object to a dict,
// numbers exact), so the two cannot drift apart. Field names are the message's (lcmtypes/server_status.lcm) plus uptime_s;
// the counters follow protocol/server_counters.h; the per-client table is "clients".
#include <string>

#include "evblcm/server_status.hpp"
#include "tools/cli/json.h"

namespace evb::client {

/// The status as a JSON object (keys in the order above).
cli::Json StatusObject(const evblcm::server_status& s);

/// StatusObject as one line (no newline), numbers as cli::JsonLine writes them.
std::string StatusJson(const evblcm::server_status& s);

}  // namespace evb::client

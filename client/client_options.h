#pragma once

#include "client/reward_client.h"
#include "tools/cli/args.h"

namespace evb::tools {

/// Takes the options every tool that talks to reward_server shares: --lcm-url, --reply-lcm-url,
/// --request-channel, --reply-prefix, --client-id, --max-in-flight, --deadline-ms, --retry-ms.
/// Values are checked by RewardClient.
client::ClientConfig TakeClientOptions(Args& args, int default_in_flight,
                                       std::chrono::milliseconds default_deadline);

/// Usage text of those options.
inline constexpr const char* kClientOptionsUsage =
    "connection: [--lcm-url URL] [--reply-lcm-url URL] [--request-channel C] [--reply-prefix P]\n"
    "            [--client-id ID] [--max-in-flight N] [--deadline-ms MS] [--retry-ms MS]\n"
    "            [--auth-key-file PATH] [--auth-window-ms MS] (a server started with the same key;\n"
    "            docs/security.md)\n"
    "            (--lcm-url defaults to LCM_DEFAULT_URL, else the host-only default; see docs/protocol.md)\n";

/// Exit code for a failed score request: 2 when the input was refused (bad request, unknown
/// model, too large, invalid argument), 3 when the server could not be reached in time, 1 else.
int ExitCodeFor(client::ScoreStatus status);

}  // namespace evb::tools

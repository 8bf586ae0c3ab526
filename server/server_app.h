#pragma once

#include <ostream>
#include <string>

namespace evb::server {

/// The reward_server program: --model NAME=PATH (repeatable), --lcm-url URL (else
/// LCM_DEFAULT_URL, else host-only udpm with ttl=0 and a 4 MB receive buffer),
/// --request-channel, --reply-prefix, --max-rows, --max-in-flight. Loads every model first and
/// exits 2 naming the bad file; then serves until SIGTERM/SIGINT (drains in-flight requests,
/// exits 0). SIGHUP reloads every model file, keeping the old model where the new file is bad.
int RunRewardServer(int argc, const char* const* argv, std::ostream& out, std::ostream& err);

/// The default LCM URL when neither --lcm-url nor LCM_DEFAULT_URL is given.
inline constexpr const char* kDefaultLcmUrl = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304";

/// The reply URL for a request URL: a udpm URL with its port plus one (LCM delivers every
/// group on a port to every subscriber of that port, so requests and replies are kept apart by
/// port); any other provider unchanged. Throws InputError for a udpm URL without a port.
std::string ReplyUrlFor(const std::string& request_url);

}  // namespace evb::server

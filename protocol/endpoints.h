#pragma once

#include <cstdint>
#include <string>

namespace evb::protocol {

/// Where requests go when neither --lcm-url nor LCM_DEFAULT_URL is given: host-only UDP
/// multicast (ttl=0) with a 4 MB kernel receive buffer (rmem_max on the project's machines).
inline constexpr const char* kDefaultLcmUrl = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304";
/// The kernel receive buffer asked for when a udpm URL names none (LCM's own default is the
/// kernel's, about 208 KB: a 750 KB request does not fit while the server is busy).
inline constexpr int64_t kDefaultRecvBufBytes = 4194304;
/// Default channel names (docs/protocol.md).
inline constexpr const char* kDefaultRequestChannel = "EVB_REWARD_REQUEST";
inline constexpr const char* kDefaultReplyPrefix = "EVB_REWARD_REPLY_";
inline constexpr const char* kDefaultStatusChannel = "EVB_REWARD_STATUS";
/// A client id has 1-40 of [A-Za-z0-9_-]; with a prefix of at most 23 characters the reply
/// channel stays within LCM's 63.
inline constexpr int kMaxClientIdLength = 40;
inline constexpr int kMaxReplyPrefixLength = 23;

/// The request URL a tool uses: the --lcm-url flag if given (non-empty), else LCM_DEFAULT_URL if
/// set and non-empty, else kDefaultLcmUrl; a udpm URL without recv_buf_size gets
/// kDefaultRecvBufBytes (WithDefaultUrlOptions).
std::string ResolveLcmUrl(const std::string& flag);

/// A udpm URL with recv_buf_size=kDefaultRecvBufBytes added when it names none; any other URL
/// unchanged.
std::string WithDefaultUrlOptions(const std::string& url);

/// The recv_buf_size a udpm URL asks for, or 0 when it names none (or is not udpm).
int64_t RequestedRecvBufBytes(const std::string& url);

/// The reply URL for a request URL: a udpm URL with its port plus one (LCM delivers every
/// group on a port to every subscriber of that port, so requests and replies are kept apart by
/// port); any other provider unchanged. Throws InputError for a udpm URL without a valid port.
std::string ReplyUrlFor(const std::string& request_url);

/// A udpm URL with its port plus offset (ReplyUrlFor is offset 1; the rollout workers use 2 and
/// 3); any other provider unchanged. Throws InputError for a udpm URL without a valid port or
/// when the shifted port leaves 1-65535.
std::string UrlWithPortOffset(const std::string& url, int offset);

/// GROUP and PORT of udpm://GROUP:PORT?...; InputError naming the URL for another provider, a
/// missing port or one outside [1, 65535] (`who` starts the first message: "a direct receiver").
void SplitUdpmGroupPort(const std::string& url, const std::string& who, std::string* group, int* port);

/// The value of option `name` in a URL's query (udpm://G:P?ttl=1&recv_buf_size=...), or "" when the
/// URL has no such option.
std::string UrlOption(const std::string& url, const std::string& name);

/// A udpm URL with its group address replaced by `group` (unless empty) and its port by `port`
/// (unless 0), its options kept; any other provider unchanged. Throws InputError for a udpm URL
/// without a valid port.
std::string UdpmUrlWith(const std::string& url, const std::string& group, int port);

/// Why `group` cannot be a reply group (empty when it can): it must be an IPv4 multicast address
/// in dotted form, 224.0.0.0/4 outside the link-local 224.0.0.0/24.
std::string MulticastGroupProblem(const std::string& group);

/// A UDP port no socket of this host is bound to at this moment (the kernel's choice from its
/// ephemeral range), for a client's own reply port; InputError if the kernel gives none.
int FreeUdpPort();

/// Whether a client id can name a reply channel: 1-40 of [A-Za-z0-9_-].
bool ValidClientId(const std::string& id);

/// A client id unique to this process and moment: "<prefix>-<pid>-<8 hex digits of entropy>", so
/// a restarted client never receives replies meant for its previous run.
std::string MakeClientId(const std::string& prefix);

/// The text of an LCM open failure: the URL and the multicast-route fix.
std::string LcmOpenError(const std::string& url);

}  // namespace evb::protocol

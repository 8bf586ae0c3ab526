#include "protocol/endpoints.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>

#include "core/base/check.h"

namespace evb::protocol {

std::string ResolveLcmUrl(const std::string& flag) {
  if (!flag.empty()) return WithDefaultUrlOptions(flag);
  const char* env = std::getenv("LCM_DEFAULT_URL");
  return WithDefaultUrlOptions(env && *env ? env : kDefaultLcmUrl);
}

std::string UrlOption(const std::string& url, const std::string& name) {
  const auto q = url.find('?');
  if (q == std::string::npos) return "";
  const std::string key = name + "=";
  for (size_t at = q + 1; at < url.size();) {
    size_t end = url.find('&', at);
    if (end == std::string::npos) end = url.size();
    if (url.compare(at, key.size(), key) == 0) return url.substr(at + key.size(), end - at - key.size());
    at = end + 1;
  }
  return "";
}

int64_t RequestedRecvBufBytes(const std::string& url) {
  if (url.rfind("udpm://", 0) != 0) return 0;
  return std::strtoll(UrlOption(url, "recv_buf_size").c_str(), nullptr, 10);
}

void SplitUdpmGroupPort(const std::string& url, const std::string& who, std::string* group, int* port) {
  const std::string scheme = "udpm://";
  EVB_THROW_UNLESS(url.rfind(scheme, 0) == 0, who << " needs a udpm URL, got " << url);
  const size_t colon = url.find(':', scheme.size());
  EVB_THROW_UNLESS(colon != std::string::npos, "udpm URL " << url << " has no port");
  *group = url.substr(scheme.size(), colon - scheme.size());
  char* end = nullptr;
  const long p = std::strtol(url.c_str() + colon + 1, &end, 10);
  EVB_THROW_UNLESS(p > 0 && p <= 65535 && (*end == '\0' || *end == '?'),
                   "udpm URL " << url << " has a bad port");
  *port = static_cast<int>(p);
}

std::string WithDefaultUrlOptions(const std::string& url) {
  if (url.rfind("udpm://", 0) != 0 || url.find("recv_buf_size=") != std::string::npos) return url;
  const char sep = url.find('?') == std::string::npos ? '?' : '&';
  return url + sep + "recv_buf_size=" + std::to_string(kDefaultRecvBufBytes);
}

std::string ReplyUrlFor(const std::string& request_url) { return UrlWithPortOffset(request_url, 1); }

namespace {

// a udpm URL as "udpm://" host ":" port rest, rest "" or "?options"; InputError without a port
struct UdpmParts {
  std::string host, port, rest;
};
UdpmParts SplitUdpm(const std::string& url) {
  const size_t scheme = std::string("udpm://").size();
  const auto colon = url.find(':', scheme);
  EVB_THROW_UNLESS(colon != std::string::npos, "udpm URL " << url << " has no port");
  auto end = url.find('?', colon);
  if (end == std::string::npos) end = url.size();
  return {url.substr(scheme, colon - scheme), url.substr(colon + 1, end - colon - 1), url.substr(end)};
}

}  // namespace

std::string UrlWithPortOffset(const std::string& url, int offset) {
  if (url.rfind("udpm://", 0) != 0) return url;
  const UdpmParts u = SplitUdpm(url);
  char* stop = nullptr;
  const long p = std::strtol(u.port.c_str(), &stop, 10);
  EVB_THROW_UNLESS(!u.port.empty() && *stop == '\0' && p > 0 && p + offset > 0 && p + offset <= 65535,
                   "udpm URL " << url << " has a bad port (or none left for +" << offset << ")");
  return "udpm://" + u.host + ":" + std::to_string(p + offset) + u.rest;
}

std::string UdpmUrlWith(const std::string& url, const std::string& group, int port) {
  if (url.rfind("udpm://", 0) != 0) return url;
  const UdpmParts u = SplitUdpm(url);
  EVB_THROW_UNLESS(port >= 0 && port <= 65535, "port " << port << " is not in 0-65535");
  return "udpm://" + (group.empty() ? u.host : group) + ":" + (port > 0 ? std::to_string(port) : u.port) + u.rest;
}

std::string MulticastGroupProblem(const std::string& group) {
  in_addr a{};
  // built by append, not operator+ (GCC 12's false -Wrestrict on a literal and a string)
  std::string why;
  if (group.size() > 15 || ::inet_pton(AF_INET, group.c_str(), &a) != 1)
    return why.append("'").append(group.substr(0, 40)).append("' is not an IPv4 address in dotted form");
  const uint32_t host = ntohl(a.s_addr);
  why = group;
  if ((host >> 28) != 0xE) return why.append(" is not a multicast address (224.0.0.0/4)");
  if ((host >> 8) == 0xE00000) return why.append(" is link-local (224.0.0.0/24, for network control)");
  return "";
}

int FreeUdpPort() {
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  EVB_THROW_UNLESS(fd >= 0, "cannot open a UDP socket to find a free reply port");
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_ANY);
  addr.sin_port = 0;  // the kernel picks
  socklen_t len = sizeof(addr);
  const bool ok = ::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) == 0 &&
                  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0;
  ::close(fd);
  EVB_THROW_UNLESS(ok && ntohs(addr.sin_port) != 0, "the kernel gave no free UDP port for a reply port");
  return ntohs(addr.sin_port);
}

bool ValidClientId(const std::string& id) {
  if (id.empty() || id.size() > static_cast<size_t>(kMaxClientIdLength)) return false;
  for (char c : id)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) return false;
  return true;
}

std::string MakeClientId(const std::string& prefix) {
  // entropy from the device and the clock: two processes with one pid (containers) still differ
  std::random_device device;
  const auto now = static_cast<uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count());
  std::mt19937_64 mix(device() ^ (now * 0x9E3779B97F4A7C15ULL) ^ static_cast<uint64_t>(getpid()));
  char tail[32];
  std::snprintf(tail, sizeof tail, "-%d-%08x", static_cast<int>(getpid()),
                static_cast<unsigned>(mix() & 0xffffffffu));
  std::string id = prefix.substr(0, static_cast<size_t>(kMaxClientIdLength) - 20) + tail;
  EVB_THROW_UNLESS(ValidClientId(id), "client id prefix '" << prefix << "' may only use [A-Za-z0-9_-]");
  return id;
}

std::string LcmOpenError(const std::string& url) {
  return "cannot open LCM at " + url +
         " (no multicast route? ip link set lo multicast on; ip route add 224.0.0.0/4 dev lo)";
}

}  // namespace evb::protocol

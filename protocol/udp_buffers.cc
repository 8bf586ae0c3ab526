#include "protocol/udp_buffers.h"

#include <sys/socket.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

namespace evb::protocol {

namespace {

// LCM's fragment: 65487 payload bytes plus headers, one datagram of slack for the one arriving
constexpr int64_t kDatagramBytes = 65536;

// inodes of the sockets in /proc/net/udp* whose local port is `port`
std::set<std::string> InodesOnPort(int port) {
  std::set<std::string> inodes;
  for (const char* table : {"/proc/net/udp", "/proc/net/udp6"}) {
    std::ifstream in(table);
    std::string line;
    std::getline(in, line);  // header
    while (std::getline(in, line)) {
      std::istringstream f(line);
      std::string sl, local, remote, st, queues, tr, retr, uid, timeout, inode;
      if (!(f >> sl >> local >> remote >> st >> queues >> tr >> retr >> uid >> timeout >> inode)) continue;
      const auto colon = local.rfind(':');
      if (colon == std::string::npos) continue;
      if (std::strtol(local.c_str() + colon + 1, nullptr, 16) == port) inodes.insert(inode);
    }
  }
  return inodes;
}

}  // namespace

int UdpmPort(const std::string& url) {
  const std::string scheme = "udpm://";
  if (url.rfind(scheme, 0) != 0) return 0;
  const auto colon = url.find(':', scheme.size());
  if (colon == std::string::npos) return 0;
  return static_cast<int>(std::strtol(url.c_str() + colon + 1, nullptr, 10));
}

std::vector<OwnSocket> OwnSockets() {
  std::vector<OwnSocket> sockets;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator("/proc/self/fd", ec)) {
    std::error_code link_ec;
    const std::string target = std::filesystem::read_symlink(entry.path(), link_ec).string();
    // "socket:[12345]"
    if (link_ec || target.rfind("socket:[", 0) != 0) continue;
    sockets.push_back({std::atoi(entry.path().filename().c_str()), target.substr(8, target.size() - 9)});
  }
  return sockets;
}

std::optional<int64_t> BoundUdpReceiveBuffer(int port) {
  if (port <= 0) return std::nullopt;
  const std::set<std::string> inodes = InodesOnPort(port);
  if (inodes.empty()) return std::nullopt;
  for (const OwnSocket& socket : OwnSockets()) {
    if (!inodes.contains(socket.inode)) continue;
    int value = 0;
    socklen_t len = sizeof value;
    if (getsockopt(socket.fd, SOL_SOCKET, SO_RCVBUF, &value, &len) == 0) return value;
  }
  return std::nullopt;
}

int64_t KernelRmemMax() {
  std::ifstream in("/proc/sys/net/core/rmem_max");
  int64_t v = 0;
  return in >> v ? v : 0;
}

int64_t LargestMessageFor(int64_t so_rcvbuf) { return std::max<int64_t>(0, so_rcvbuf / 2 - kDatagramBytes); }

std::string ReceiveBufferWarning(const std::string& who, const std::string& url, int64_t so_rcvbuf, int64_t largest) {
  if (LargestMessageFor(so_rcvbuf) >= largest) return "";
  std::ostringstream w;
  const int64_t need = 2 * (largest + kDatagramBytes);
  w << who << ": warning: the kernel receive buffer (SO_RCVBUF " << so_rcvbuf << " bytes, about "
    << LargestMessageFor(so_rcvbuf) << " usable) cannot hold a message of " << largest << " bytes while busy: such "
    << "messages will be lost and retried. Ask for more with recv_buf_size=" << need / 2 << " in the URL (" << url
    << ") and allow it with 'sysctl -w net.core.rmem_max=" << need / 2 << "' (now " << KernelRmemMax() << ")";
  return w.str();
}

}  // namespace evb::protocol

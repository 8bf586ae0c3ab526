#include "protocol/publisher.h"

#include <arpa/inet.h>

#include <cstdio>
#include <fstream>
#include <utility>

#include "core/base/check.h"
#include "protocol/endpoints.h"

namespace evb::protocol {

Publisher::Publisher(std::shared_ptr<lcm::LCM> lcm) : lcm_(std::move(lcm)) { EVB_DEMAND(lcm_ != nullptr); }

Publisher::Publisher(std::unique_ptr<UdpmSender> sender) : sender_(std::move(sender)) {
  EVB_DEMAND(sender_ != nullptr);
}

int Publisher::Publish(const std::string& channel, const void* data, size_t size) {
  if (sender_) return sender_->Publish(channel, data, size);
  return lcm_->publish(channel, data, static_cast<unsigned>(size));
}

std::shared_ptr<Publisher> OpenPublisher(const std::string& url) {
  if (url.rfind("udpm://", 0) == 0) return std::make_shared<Publisher>(std::make_unique<UdpmSender>(url));
  auto lcm = std::make_shared<lcm::LCM>(url);
  EVB_THROW_UNLESS(lcm->good(), LcmOpenError(url));
  return std::make_shared<Publisher>(std::move(lcm));
}

bool HostJoinedGroup(const std::string& group) {
  in_addr want{};
  if (inet_pton(AF_INET, group.c_str(), &want) != 1) return false;
  // /proc/net/igmp: an interface line, then one indented line per group, its address the
  // in_addr's 32 bits in hex (as stored: network byte order read as a host integer)
  std::ifstream in("/proc/net/igmp");
  std::string line;
  char hex[9];
  std::snprintf(hex, sizeof hex, "%08X", want.s_addr);
  while (std::getline(in, line))
    if (!line.empty() && (line[0] == '\t' || line[0] == ' ') && line.find(hex) != std::string::npos) return true;
  return false;
}

}  // namespace evb::protocol

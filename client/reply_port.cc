#include "client/reply_port.h"

#include <algorithm>

#include "core/base/check.h"

namespace evb::client {

std::unique_ptr<protocol::UdpmReceiver> OpenReceiverOnFreePort(const std::function<int()>& pick_port,
                                                               const std::function<std::string(int)>& url_of,
                                                               const std::vector<int>& avoid,
                                                               size_t max_message_bytes, int* port,
                                                               int attempts) {
  EVB_DEMAND(attempts >= 1);
  std::string last_error;
  for (int attempt = 0; attempt < attempts; ++attempt) {
    const int candidate = pick_port();
    if (candidate <= 0 || std::find(avoid.begin(), avoid.end(), candidate) != avoid.end()) continue;
    try {
      auto receiver = std::make_unique<protocol::UdpmReceiver>(url_of(candidate), max_message_bytes);
      *port = candidate;
      return receiver;
    } catch (const InputError& e) {
      last_error = e.what();  // taken meanwhile: another one
    }
  }
  throw InputError("no reply port of this client's own could be opened in " + std::to_string(attempts) +
                   " attempts (each a port the kernel reported free); the last: " +
                   (last_error.empty() ? std::string("no usable port was offered") : last_error));
}

}  // namespace evb::client

#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "core/base/random.h"

namespace evb::tools {

/// What the relay does to each message it receives: drop it with probability `drop`; otherwise
/// deliver it after a delay drawn uniformly from [delay_min, delay_max], and with probability
/// `duplicate` deliver a second copy after its own delay. Independent delays reorder messages.
struct FaultSettings {
  double drop = 0.0;
  double duplicate = 0.0;
  std::chrono::microseconds delay_min{0}, delay_max{0};
  uint64_t seed = 1;
  /// Throws InputError naming the setting out of range.
  void Validate() const;
};

/// The fate of one message: the delays of its copies (none: dropped).
std::vector<std::chrono::microseconds> PlanDeliveries(const FaultSettings& settings, Rng& rng);

/// Counters of one direction (monotonic).
struct RelayCounters {
  int64_t received = 0;    ///< messages taken off the input URL
  int64_t dropped = 0;     ///< not forwarded
  int64_t duplicated = 0;  ///< forwarded twice
  int64_t forwarded = 0;   ///< copies published on the output URL (duplicates counted twice)
  int64_t reordered = 0;   ///< copies published before a copy of a message received earlier
};

/// A fault-injecting LCM relay between clients and a reward_server on different URLs: requests
/// published on the client URL's port are forwarded to the server URL's port, and replies and
/// status from the server URL's reply port to the client URL's reply port (protocol::ReplyUrlFor),
/// each with the faults of FaultSettings. Every channel is relayed as it is. The relay's input
/// instances subscribe (and bind) only the two input ports, its output instances only publish, so
/// it never hears its own messages.
///
/// Threading: Run() pumps both inputs and delivers from one scheduler until Stop() (safe from any
/// thread or a signal handler through the flag given to Run).
class FaultRelay {
 public:
  /// Opens the four LCM instances; throws InputError naming a URL that does not open.
  FaultRelay(const std::string& client_url, const std::string& server_url, const FaultSettings& settings);
  ~FaultRelay();
  FaultRelay(const FaultRelay&) = delete;
  FaultRelay& operator=(const FaultRelay&) = delete;

  /// Relays until *stop becomes true (or for `duration` when positive); delivers what is due.
  void Run(const std::atomic<bool>* stop, std::chrono::milliseconds duration);
  /// Requests (client to server) and replies (server to client).
  RelayCounters requests() const;
  RelayCounters replies() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace evb::tools

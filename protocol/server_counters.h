#pragma once

#include <cstdint>
#include <string>

#include "evblcm/server_status.hpp"

namespace evb::protocol {

/// The reward server's counters, one row each: name (also the field of ServerCounters and of
/// lcmtypes/server_status.lcm, which must exist there) and what it counts. Adding a counter is a
/// row here and the field in the schema; the server's struct, its status message, its stop line
/// and reward_status iterate kServerCounterFields.
#define EVB_SERVER_COUNTERS(X)                                                          \
  X(requests, "messages received on the request channel")                               \
  X(replies_ok, "requests answered OK")                                                 \
  X(rows, "rows scored")                                                                \
  X(batches, "Score calls (requests coalesced into one)")                               \
  X(rejected_overloaded, "answered REJECTED_OVERLOADED (refused at admission or preempted)") \
  X(deadline_expired, "answered DEADLINE_EXCEEDED: their deadline passed before scoring")   \
  X(duplicate_requests, "retries of a request still in flight: ignored, answered once") \
  X(decode_errors, "not a reward_request, or a broken layout: nobody to answer")        \
  X(client_id_errors, "a client id that cannot name a reply channel: nobody to answer") \
  X(bad_request, "answered BAD_REQUEST (sizes, dimensions, values)")                    \
  X(unknown_model, "answered UNKNOWN_MODEL")                                            \
  X(too_large, "answered TOO_LARGE")                                                    \
  X(internal_errors, "scoring or handling failed inside the server")                    \
  X(publish_errors, "replies or status messages LCM did not send")                      \
  X(auth_rejected, "refused by authentication (AuthError): no reply")

/// Counters since start (monotonic), errors by kind: one int64 per EVB_SERVER_COUNTERS row.
struct ServerCounters {
#define EVB_SERVER_COUNTER_MEMBER(name, description) int64_t name = 0;
  EVB_SERVER_COUNTERS(EVB_SERVER_COUNTER_MEMBER)
#undef EVB_SERVER_COUNTER_MEMBER
  /// Requests answered with an error status, or unanswerable (every kind above but overload).
  int64_t errors() const {
    return decode_errors + client_id_errors + bad_request + unknown_model + too_large + internal_errors +
           auth_rejected;
  }
};

/// A counter's row: its name, what it counts, and where it lives in ServerCounters and in the
/// status message.
struct ServerCounterField {
  const char* name;
  const char* description;
  int64_t ServerCounters::*value;
  int64_t evblcm::server_status::*status;
};

/// Every server counter, in the schema's order.
inline constexpr ServerCounterField kServerCounterFields[] = {
#define EVB_SERVER_COUNTER_ROW(name, description) \
  {#name, description, &ServerCounters::name, &evblcm::server_status::name},
    EVB_SERVER_COUNTERS(EVB_SERVER_COUNTER_ROW)
#undef EVB_SERVER_COUNTER_ROW
};

/// The counters of a status message.
inline ServerCounters CountersOf(const evblcm::server_status& status) {
  ServerCounters c;
  for (const ServerCounterField& f : kServerCounterFields) c.*f.value = status.*f.status;
  return c;
}

/// Copies the counters into a status message.
inline void CopyCounters(const ServerCounters& counters, evblcm::server_status* status) {
  for (const ServerCounterField& f : kServerCounterFields) status->*f.status = counters.*f.value;
}

/// "requests=1 replies_ok=1 ..." in table order (the server's stop line).
inline std::string FormatCounters(const ServerCounters& counters) {
  std::string line;
  for (const ServerCounterField& f : kServerCounterFields)
    line += (line.empty() ? "" : " ") + std::string(f.name) + "=" + std::to_string(counters.*f.value);
  return line;
}

}  // namespace evb::protocol

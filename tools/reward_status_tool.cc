// reward_status: print a running reward_server's status message.
#include <chrono>
#include <iomanip>
#include <lcm/lcm-cpp.hpp>
#include <sstream>

#include "core/base/check.h"
#include "evblcm/server_status.hpp"
#include "protocol/endpoints.h"
#include "protocol/wire_decode.h"
#include "tools/cli/args.h"
#include "tools/client_commands.h"

namespace evb::tools {

namespace {
constexpr const char* kUsage =
    "usage: reward_status [--lcm-url URL] [--reply-lcm-url URL] [--status-channel C] [--timeout-ms MS]\n"
    "                     [--count N] [--json]\n"
    "waits for the server's next status message (published every second by default) and prints it;\n"
    "--count N prints N messages (0: until interrupted). Exit 3 if none arrives within --timeout-ms.\n";

class Receiver {
 public:
  // raw bytes, checked before lcm-gen's decode may size an array from a length field
  void Handle(const lcm::ReceiveBuffer* buffer, const std::string&) {
    std::string problem;
    auto s = protocol::DecodeStatus(buffer->data, buffer->data_size, &problem);
    if (!s) {
      ++malformed;
      last_problem = problem;
      return;
    }
    latest = std::move(*s);
    ++received;
  }
  evblcm::server_status latest;
  int received = 0;
  int malformed = 0;
  std::string last_problem;
};

std::string Json(const evblcm::server_status& s) {
  JsonObject o;
  o.Add("server_id", s.server_id).Add("utime", static_cast<long long>(s.utime));
  o.Add("uptime_s", static_cast<double>(s.utime - s.start_utime) * 1e-6).Add("stopping", int{s.stopping});
  std::string models = "[";
  for (size_t i = 0; i < s.models.size(); ++i) {
    const auto& m = s.models[i];
    JsonObject mo;
    mo.Add("name", m.name).Add("estimator", m.estimator).Add("obs_dim", m.obs_dim).Add("act_dim", m.act_dim);
    mo.Add("tau", m.tau).Add("power", m.power).Add("loads", m.loads);
    if (i > 0) models += ",";
    models += mo.str();
  }
  o.AddRaw("models", models + "]");
  const std::pair<const char*, int64_t> counters[] = {{"requests", s.requests},
                                                      {"replies_ok", s.replies_ok},
                                                      {"rows", s.rows},
                                                      {"batches", s.batches},
                                                      {"rejected_overloaded", s.rejected_overloaded},
                                                      {"duplicate_requests", s.duplicate_requests},
                                                      {"decode_errors", s.decode_errors},
                                                      {"client_id_errors", s.client_id_errors},
                                                      {"bad_request", s.bad_request},
                                                      {"unknown_model", s.unknown_model},
                                                      {"too_large", s.too_large},
                                                      {"internal_errors", s.internal_errors},
                                                      {"publish_errors", s.publish_errors},
                                                      {"auth_rejected", s.auth_rejected}};
  for (const auto& [k, v] : counters) o.Add(k, static_cast<long long>(v));
  o.Add("queue_depth", s.queue_depth).Add("in_flight", s.in_flight).Add("max_in_flight", s.max_in_flight);
  o.Add("latency_window", s.latency_window).Add("latency_p50_us", s.latency_p50_us);
  o.Add("latency_p90_us", s.latency_p90_us).Add("latency_p99_us", s.latency_p99_us);
  o.Add("latency_max_us", s.latency_max_us).Add("mean_batch_rows", s.mean_batch_rows);
  return o.str();
}

std::string Text(const evblcm::server_status& s) {
  std::ostringstream t;
  t << std::setprecision(4);
  t << "server " << s.server_id << "  up " << static_cast<double>(s.utime - s.start_utime) * 1e-6 << " s"
    << (s.stopping ? "  (stopping)" : "") << "\n";
  for (const auto& m : s.models)
    t << "  model " << m.name << ": " << m.estimator << ", obs_dim " << m.obs_dim << ", act_dim " << m.act_dim
      << ", tau " << m.tau << ", power " << m.power << ", loaded " << m.loads << "x\n";
  t << "  requests " << s.requests << ", ok " << s.replies_ok << ", rows " << s.rows << ", batches "
    << s.batches << " (mean " << s.mean_batch_rows << " rows)\n";
  t << "  rejected_overloaded " << s.rejected_overloaded << ", duplicate_requests " << s.duplicate_requests
    << "; errors: decode " << s.decode_errors << ", client_id " << s.client_id_errors << ", bad_request "
    << s.bad_request << ", unknown_model " << s.unknown_model << ", too_large " << s.too_large
    << ", internal " << s.internal_errors << ", publish " << s.publish_errors << ", auth " << s.auth_rejected
    << (s.auth_key_id.empty() ? " (no authentication)" : " (requests sealed with key " + s.auth_key_id + ")")
    << "\n";
  t << "  queue " << s.queue_depth << ", in flight " << s.in_flight << " / " << s.max_in_flight << "\n";
  t << "  latency over the last " << s.latency_window << " ok replies: p50 " << s.latency_p50_us * 1e-3
    << " ms, p90 " << s.latency_p90_us * 1e-3 << " ms, p99 " << s.latency_p99_us * 1e-3 << " ms, max "
    << s.latency_max_us * 1e-3 << " ms\n";
  return t.str();
}
}  // namespace

int RunRewardStatus(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  return RunTool("reward_status", kUsage, argc, argv, out, err, [&](Args& args) {
    const std::string url = protocol::ResolveLcmUrl(args.TakeString("lcm-url", ""));
    const std::string reply_url = args.TakeString("reply-lcm-url", protocol::ReplyUrlFor(url));
    const std::string channel = args.TakeString("status-channel", protocol::kDefaultStatusChannel);
    const long long timeout_ms = args.TakeInt("timeout-ms", 3000);
    const long long count = args.TakeInt("count", 1);
    const bool json = args.TakeFlag("json");
    args.RejectRest("reward_status");
    EVB_THROW_UNLESS(timeout_ms > 0, "--timeout-ms must be positive, got " << timeout_ms);
    EVB_THROW_UNLESS(count >= 0, "--count must be >= 0, got " << count);

    lcm::LCM lcm(reply_url);
    EVB_THROW_UNLESS(lcm.good(), protocol::LcmOpenError(reply_url));
    Receiver receiver;
    lcm.subscribe(channel, &Receiver::Handle, &receiver);
    for (long long printed = 0; count == 0 || printed < count; ++printed) {
      const int before = receiver.received;
      const auto give_up = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
      while (receiver.received == before && std::chrono::steady_clock::now() < give_up) lcm.handleTimeout(50);
      if (receiver.received == before) {
        err << "reward_status: no server_status on " << channel << " at " << reply_url << " within "
            << timeout_ms << " ms (is reward_server running with the same --lcm-url and --status-channel?)\n";
        if (receiver.malformed > 0)
          err << "reward_status: " << receiver.malformed
              << " malformed message(s) on that channel; last: " << receiver.last_problem << "\n";
        return 3;
      }
      out << (json ? Json(receiver.latest) + "\n" : Text(receiver.latest)) << std::flush;
    }
    return 0;
  });
}

}  // namespace evb::tools

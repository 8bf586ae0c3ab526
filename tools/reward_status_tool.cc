// reward_status: print a running reward_server's status message.
#include <chrono>
#include <iomanip>
#include <lcm/lcm-cpp.hpp>
#include <sstream>

#include "core/base/check.h"
#include "evblcm/server_status.hpp"
#include "protocol/endpoints.h"
#include "protocol/channel.h"
#include "protocol/server_counters.h"
#include "tools/cli/args.h"
#include "tools/client_commands.h"

namespace evb::tools {

namespace {
constexpr const char* kUsage =
    "usage: reward_status [--lcm-url URL] [--reply-lcm-url URL] [--status-channel C] [--timeout-ms MS]\n"
    "                     [--count N] [--json]\n"
    "waits for the server's next status message (published every second by default) and prints it;\n"
    "--count N prints N messages (0: until interrupted). Exit 3 if none arrives within --timeout-ms.\n";

// what the status channel delivered: checked before lcm-gen's decode may size an array from a
// length field (protocol::Channel)
struct Received {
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
  for (const protocol::ServerCounterField& f : protocol::kServerCounterFields)
    o.Add(f.name, static_cast<long long>(s.*f.status));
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
  // the counters in table order, six to a line
  for (size_t k = 0; k < std::size(protocol::kServerCounterFields); ++k) {
    const protocol::ServerCounterField& f = protocol::kServerCounterFields[k];
    t << (k == 0 ? "  " : k % 6 == 0 ? "\n  " : ", ") << f.name << " " << s.*f.status;
  }
  t << "\n  mean batch " << s.mean_batch_rows << " rows; "
    << (s.auth_key_id.empty() ? "no authentication" : "requests sealed with key " + s.auth_key_id) << "\n";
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
    Received receiver;
    protocol::Channel<evblcm::server_status> status(lcm, channel);
    status.Subscribe(
        [&](evblcm::server_status&& s) {
          receiver.latest = std::move(s);
          ++receiver.received;
        },
        [&](const protocol::Rejection& r) {
          ++receiver.malformed;
          receiver.last_problem = r.detail;
        });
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

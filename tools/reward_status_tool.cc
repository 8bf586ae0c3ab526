// reward_status: print a running reward_server's status message.
#include <chrono>
#include <iomanip>
#include <lcm/lcm-cpp.hpp>
#include <sstream>

#include "client/status_json.h"
#include "core/base/check.h"
#include "evblcm/server_status.hpp"
#include "protocol/endpoints.h"
#include "protocol/channel.h"
#include "protocol/server_counters.h"
#include "tools/cli/flags.h"
#include "tools/client_commands.h"

namespace evb::tools {

namespace {
constexpr const char* kAbout =
    "reward_status: waits for the server's next status message (published every second by default)\n"
    "and prints it; --count N prints N messages (0: until interrupted). Exit 3 if none arrives within\n"
    "--timeout-ms. --health: print one line and exit 0 when the server is ready (a status arrived,\n"
    "it is not stopping and holds a model; with --model NAME, that one), 1 when it is not, 3 when\n"
    "no status arrived (for systemd and container health checks). A server with --auth-key-file\n"
    "seals its status: pass the same key.";

// what the status channel delivered: checked before lcm-gen's decode may size an array from a
// length field (protocol::Channel)
struct Received {
  evblcm::server_status latest;
  int received = 0;
  int malformed = 0;
  std::string last_problem;
};

std::string Text(const evblcm::server_status& s) {
  std::ostringstream t;
  t << std::setprecision(4);
  t << "server " << s.server_id << "  up " << static_cast<double>(s.utime - s.start_utime) * 1e-6 << " s"
    << (s.stopping ? "  (stopping)" : "") << "\n";
  for (const auto& m : s.models)
    t << "  model " << m.name << ": " << m.estimator << ", obs_dim " << m.obs_dim << ", act_dim " << m.act_dim
      << ", tau " << m.tau << ", power " << m.power << ", " << m.precision << ", loaded "
      << m.loads << "x\n";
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
  t << "  receive buffer " << s.recv_buf_bytes << " bytes (SO_RCVBUF), largest request " << s.max_request_bytes
    << " bytes; protocol version " << s.protocol_version << "\n";
  if (!s.tenants.empty()) {
    t << "  clients (or groups), busiest first:\n";
    t << "    " << std::left << std::setw(42) << "name" << std::right << std::setw(10) << "requests" << std::setw(12)
      << "rows" << std::setw(10) << "rejected" << std::setw(10) << "expired" << std::setw(10) << "in flight"
      << std::setw(10) << "p50 ms" << std::setw(10) << "p99 ms" << "\n";
    for (const auto& c : s.tenants)
      t << "    " << std::left << std::setw(42) << c.name << std::right << std::setw(10) << c.requests << std::setw(12)
        << c.rows << std::setw(10) << c.rejected << std::setw(10) << c.deadline_expired << std::setw(10)
        << c.in_flight << std::setw(10) << c.latency_p50_us * 1e-3 << std::setw(10) << c.latency_p99_us * 1e-3
        << "\n";
  }
  return t.str();
}

// ready: serving (not stopping) and holding a model (the named one, if any)
bool Ready(const evblcm::server_status& s, const std::string& model, std::string* why) {
  if (s.stopping) {
    *why = "stopping";
    return false;
  }
  if (s.models.empty()) {
    *why = "holds no model";
    return false;
  }
  if (model.empty()) return true;
  for (const auto& m : s.models)
    if (m.name == model) return true;
  *why = "holds no model '" + model + "'";
  return false;
}
}  // namespace

int RunRewardStatus(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  CLI::App app(kAbout, "reward_status");
  std::string url, reply_url, channel = protocol::kDefaultStatusChannel;
  long long timeout_ms = 3000, count = 1;
  bool json = false, health = false;
  std::string auth_key_file, model;
  app.add_option("--lcm-url", url, "the server's request URL (default: LCM_DEFAULT_URL, else the host-only default)");
  app.add_option("--reply-lcm-url", reply_url, "where the status arrives (default: the request URL's port + 1)");
  app.add_option("--status-channel", channel)->capture_default_str();
  app.add_option("--timeout-ms", timeout_ms, "waiting for each message")->capture_default_str();
  app.add_option("--count", count, "messages to print (0: until interrupted)")->capture_default_str();
  app.add_flag("--json", json, "each message as one JSON line");
  app.add_flag("--health", health, "exit 0 if the server is ready, 1 if not, 3 if silent");
  app.add_option("--model", model, "with --health: the model that must be held");
  app.add_option("--auth-key-file", auth_key_file, "the server's key: its status is sealed (docs/security.md)");
  return cli::RunTool(app, argc, argv, out, err, [&] {
    url = protocol::ResolveLcmUrl(url);
    if (reply_url.empty()) reply_url = protocol::ReplyUrlFor(url);
    EVB_THROW_UNLESS(timeout_ms > 0, "--timeout-ms must be positive, got " << timeout_ms);
    EVB_THROW_UNLESS(count >= 0, "--count must be >= 0, got " << count);

    lcm::LCM lcm(reply_url);
    EVB_THROW_UNLESS(lcm.good(), protocol::LcmOpenError(reply_url));
    Received receiver;
    std::shared_ptr<const protocol::AuthKey> key;
    if (!auth_key_file.empty())
      key = std::make_shared<const protocol::AuthKey>(protocol::AuthKey::FromFile(auth_key_file));
    protocol::Channel<evblcm::server_status> status(lcm, channel,
                                                   protocol::KeyedOptions(key, std::chrono::milliseconds(10000)));
    if (health) count = 1;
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
              << " message(s) on that channel refused (undecodable, or sealed with a key this side lacks); last: "
              << receiver.last_problem << "\n";
        return 3;
      }
      if (health) {
        std::string why;
        const bool ready = Ready(receiver.latest, model, &why);
        out << "reward_status: " << receiver.latest.server_id << (ready ? " ready" : " not ready: " + why) << "\n";
        return ready ? 0 : 1;
      }
      out << (json ? client::StatusJson(receiver.latest) + "\n" : Text(receiver.latest)) << std::flush;
    }
    return 0;
  });
}

}  // namespace evb::tools

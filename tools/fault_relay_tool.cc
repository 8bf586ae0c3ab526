// fault_relay: a fault-injecting LCM relay between reward clients and a reward_server (drops,
// duplicates, delays and so reorders messages), for fault tests.
#include <signal.h>

#include <atomic>
#include <iomanip>

#include "core/base/check.h"
#include "protocol/endpoints.h"
#include "tools/cli/flags.h"
#include "tools/cli/json.h"
#include "tools/client_commands.h"
#include "tools/fault_relay.h"

namespace evb::tools {

namespace {

constexpr const char* kAbout =
    "fault_relay: forwards every message published on the client URL's port to the server URL's port (requests),\n"
    "and every message on the server URL's reply port (port + 1) to the client URL's reply port\n"
    "(replies and status). Each message is dropped with probability P (default 0), else delivered\n"
    "after a delay uniform in [MIN, MAX] ms (default 0:0; independent delays reorder messages), and\n"
    "with probability --duplicate delivered twice. Runs for T seconds (default 0: until SIGTERM or\n"
    "SIGINT), then prints per direction: received, dropped, duplicated, forwarded, reordered.\n"
    "Clients use --lcm-url CLIENT_URL; reward_server uses --lcm-url SERVER_URL.";

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

void Print(std::ostream& out, const char* name, const RelayCounters& c) {
  out << "fault_relay: " << name << ": received " << c.received << ", dropped " << c.dropped
      << ", duplicated " << c.duplicated << ", forwarded " << c.forwarded << ", reordered " << c.reordered
      << "\n";
}

void AddJson(cli::Json& j, const std::string& prefix, const RelayCounters& c) {
  j[prefix + "_received"] = c.received;
  j[prefix + "_dropped"] = c.dropped;
  j[prefix + "_duplicated"] = c.duplicated;
  j[prefix + "_forwarded"] = c.forwarded;
  j[prefix + "_reordered"] = c.reordered;
}

}  // namespace

int RunFaultRelay(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  CLI::App app(kAbout, "fault_relay");
  std::string client_url, server_url, delay = "0:0";
  FaultSettings s;
  double seconds = 0.0;
  bool json = false;
  app.add_option("--client-url", client_url, "the URL the clients use")->required();
  app.add_option("--server-url", server_url, "the URL reward_server uses")->required();
  app.add_option("--drop", s.drop, "probability of dropping a message")->capture_default_str();
  app.add_option("--duplicate", s.duplicate, "probability of delivering a message twice")->capture_default_str();
  app.add_option("--delay-ms", delay, "MIN:MAX: each message's delay, uniform in [MIN, MAX] ms")
      ->capture_default_str();
  app.add_option("--seed", s.seed, "seeds the faults")->capture_default_str();
  app.add_option("--seconds", seconds, "how long to run (0: until SIGTERM or SIGINT)")->capture_default_str();
  app.add_flag("--json", json, "print the counters as one JSON line");
  return cli::RunTool(app, argc, argv, out, err, [&] {
    const size_t colon = delay.find(':');
    EVB_THROW_UNLESS(colon != std::string::npos, "--delay-ms must be MIN:MAX in ms, got '" << delay << "'");
    try {
      s.delay_min = std::chrono::microseconds(static_cast<int64_t>(std::stod(delay.substr(0, colon)) * 1000));
      s.delay_max =
          std::chrono::microseconds(static_cast<int64_t>(std::stod(delay.substr(colon + 1)) * 1000));
    } catch (const std::exception&) {
      EVB_THROW_UNLESS(false, "--delay-ms must be MIN:MAX in ms, got '" << delay << "'");
    }
    EVB_THROW_UNLESS(seconds >= 0, "--seconds must be >= 0, got " << seconds);
    EVB_THROW_UNLESS(client_url != server_url, "--client-url and --server-url must differ");

    FaultRelay relay(client_url, server_url, s);
    struct sigaction sa = {};
    sa.sa_handler = OnSignal;
    sigemptyset(&sa.sa_mask);
    ::sigaction(SIGTERM, &sa, nullptr);
    ::sigaction(SIGINT, &sa, nullptr);
    err << "fault_relay: " << client_url << " <-> " << server_url << ", drop " << s.drop << ", duplicate "
        << s.duplicate << ", delay " << delay << " ms, seed " << s.seed << std::endl;
    relay.Run(&g_stop, std::chrono::milliseconds(static_cast<int64_t>(seconds * 1000)));
    if (json) {
      cli::Json j;
      AddJson(j, "requests", relay.requests());
      AddJson(j, "replies", relay.replies());
      out << cli::JsonLine(j) << "\n";
    } else {
      Print(out, "requests", relay.requests());
      Print(out, "replies", relay.replies());
    }
    return 0;
  });
}

}  // namespace evb::tools

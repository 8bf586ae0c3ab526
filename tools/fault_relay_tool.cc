// fault_relay: a fault-injecting LCM relay between reward clients and a reward_server (drops,
// duplicates, delays and so reorders messages), for fault tests.
#include <signal.h>

#include <atomic>
#include <iomanip>

#include "core/base/check.h"
#include "protocol/endpoints.h"
#include "tools/cli/args.h"
#include "tools/client_commands.h"
#include "tools/fault_relay.h"

namespace evb::tools {

namespace {

constexpr const char* kUsage =
    "usage: fault_relay --client-url URL --server-url URL [--drop P] [--duplicate P] [--delay-ms MIN:MAX]\n"
    "                   [--seed S] [--seconds T] [--json]\n"
    "forwards every message published on the client URL's port to the server URL's port (requests),\n"
    "and every message on the server URL's reply port (port + 1) to the client URL's reply port\n"
    "(replies and status). Each message is dropped with probability P (default 0), else delivered\n"
    "after a delay uniform in [MIN, MAX] ms (default 0:0; independent delays reorder messages), and\n"
    "with probability --duplicate delivered twice. Runs for T seconds (default 0: until SIGTERM or\n"
    "SIGINT), then prints per direction: received, dropped, duplicated, forwarded, reordered.\n"
    "Clients use --lcm-url CLIENT_URL; reward_server uses --lcm-url SERVER_URL.\n";

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

void Print(std::ostream& out, const char* name, const RelayCounters& c) {
  out << "fault_relay: " << name << ": received " << c.received << ", dropped " << c.dropped
      << ", duplicated " << c.duplicated << ", forwarded " << c.forwarded << ", reordered " << c.reordered
      << "\n";
}

void AddJson(JsonObject& j, const std::string& prefix, const RelayCounters& c) {
  j.Add(prefix + "_received", static_cast<long long>(c.received))
      .Add(prefix + "_dropped", static_cast<long long>(c.dropped))
      .Add(prefix + "_duplicated", static_cast<long long>(c.duplicated))
      .Add(prefix + "_forwarded", static_cast<long long>(c.forwarded))
      .Add(prefix + "_reordered", static_cast<long long>(c.reordered));
}

}  // namespace

int RunFaultRelay(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  return RunTool("fault_relay", kUsage, argc, argv, out, err, [&](Args& args) {
    const std::string client_url = args.TakeRequired("client-url", "the URL the clients use");
    const std::string server_url = args.TakeRequired("server-url", "the URL reward_server uses");
    FaultSettings s;
    s.drop = args.TakeDouble("drop", 0.0);
    s.duplicate = args.TakeDouble("duplicate", 0.0);
    const std::string delay = args.TakeString("delay-ms", "0:0");
    const size_t colon = delay.find(':');
    EVB_THROW_UNLESS(colon != std::string::npos, "--delay-ms must be MIN:MAX in ms, got '" << delay << "'");
    try {
      s.delay_min = std::chrono::microseconds(static_cast<int64_t>(std::stod(delay.substr(0, colon)) * 1000));
      s.delay_max =
          std::chrono::microseconds(static_cast<int64_t>(std::stod(delay.substr(colon + 1)) * 1000));
    } catch (const std::exception&) {
      EVB_THROW_UNLESS(false, "--delay-ms must be MIN:MAX in ms, got '" << delay << "'");
    }
    s.seed = static_cast<uint64_t>(args.TakeInt("seed", 1));
    const double seconds = args.TakeDouble("seconds", 0.0);
    const bool json = args.TakeFlag("json");
    args.RejectRest("fault_relay");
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
      JsonObject j;
      AddJson(j, "requests", relay.requests());
      AddJson(j, "replies", relay.replies());
      out << j.str() << "\n";
    } else {
      Print(out, "requests", relay.requests());
      Print(out, "replies", relay.replies());
    }
    return 0;
  });
}

}  // namespace evb::tools

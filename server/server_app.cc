#include "server/server_app.h"

#include <pthread.h>
#include <signal.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cstdlib>
#include <memory>
#include <optional>
#include <sstream>

#include "core/base/check.h"
#include "protocol/endpoints.h"
#include "protocol/publisher.h"
#include "protocol/udp_buffers.h"
#include "server/log_line.h"
#include "server/metrics.h"
#include "server/reward_server.h"
#include "tools/cli/flags.h"

namespace evb::server {

namespace {
constexpr const char* kAbout =
    "reward_server: serves support rewards from model files over LCM. Defaults and meaning:\n"
    "docs/server.md. SIGTERM / SIGINT: drain in-flight requests and exit 0. SIGHUP: reload every\n"
    "model file, keeping the old model where the new file is bad.";

// what the command line says
struct Options {
  std::vector<std::string> model_specs;  // NAME=PATH
  std::string url, reply_url, auth_key_file;
  long long auth_window_ms = 0, threads = 0;
  int metrics_port = -1;  // -1: no metrics endpoint
  std::string metrics_address = "127.0.0.1";
  std::string request_receiver = "direct";  // or "lcm" (--request-receiver)
  ServerConfig config;
};

void AddOptions(CLI::App& app, Options* o) {
  ServerConfig& c = o->config;
  o->auth_window_ms = c.auth_window.count();
  app.add_option("--model", o->model_specs, "NAME=PATH, a model file from reward_fit under NAME (repeatable)")
      ->allow_extra_args(false);
  app.add_option("--lcm-url", o->url, "the request URL (default: LCM_DEFAULT_URL, else the host-only default)");
  app.add_option("--reply-lcm-url", o->reply_url, "replies and status (default: the request URL's port + 1)");
  app.add_option("--request-channel", c.request_channel)->capture_default_str();
  app.add_option("--reply-prefix", c.reply_prefix, "replies go to PREFIX + client id")->capture_default_str();
  app.add_option("--status-channel", c.status_channel)->capture_default_str();
  app.add_option("--max-reply-ports", c.max_reply_ports,
                 "clients' own reply ports kept open at once (least recently used closed first)")
      ->capture_default_str();
  app.add_option("--status-period-ms", c.status_period_ms, "0: status only at start and stop")
      ->capture_default_str();
  app.add_option("--max-rows", c.limits.max_rows, "rows of one request, at most")->capture_default_str();
  app.add_option("--max-in-flight", c.max_in_flight, "requests admitted and not yet answered, at most")
      ->capture_default_str();
  app.add_option("--max-queued-rows", c.max_queued_rows, "rows of those requests, at most")->capture_default_str();
  app.add_option("--batch-rows", c.batching.max_batch_rows, "rows of a coalesced batch, at most")
      ->capture_default_str();
  app.add_option("--batch-delay-us", c.batching.max_queue_delay_us, "a request's wait for others to join it")
      ->capture_default_str();
  app.add_option("--batch-workers", c.batching.workers, "threads scoring batches")->capture_default_str();
  app.add_option("--express-rows", c.batching.express_rows,
                 "the express lane scores whole requests of up to this many rows when next in the fair queue "
                 "(0: no express lane)")
      ->capture_default_str();
  app.add_option("--inline-rows", c.batching.inline_rows,
                 "the receive thread scores what one read of the socket brought itself when that is all there is "
                 "to score, of one model and at most this many rows (0: always a batch worker or the express lane)")
      ->capture_default_str();
  app.add_option("--scoring-nice", c.batching.scoring_nice,
                 "nice levels added to the threads that score batches, so receiving and replying (and the "
                 "host's other processes) go first (0: one priority)")
      ->capture_default_str();
  app.add_option("--max-batch-ms", c.batching.max_batch_ms,
                 "compute bound of a batch: the model's measured rows/s x this (0: --batch-rows only)")
      ->capture_default_str();
  auto& sched = c.batching.scheduling;
  app.add_option("--client-max-in-flight", sched.tenant_max_in_flight,
                 "requests one client (or group) may have admitted and unanswered")
      ->capture_default_str();
  app.add_option("--client-max-rows", sched.tenant_max_rows, "rows of those requests, at most")->capture_default_str();
  app.add_option("--quantum-rows", sched.quantum_rows, "rows one turn of a client adds to a batch at most")
      ->capture_default_str();
  app.add_option("--starvation-batches", sched.starvation_batches,
                 "batches a waiting lower priority class waits at most")
      ->capture_default_str();
  app.add_option("--anticipation-us", sched.anticipation_us,
                 "how long a pipelining client behind the others is waited for after its last arrival before a "
                 "client ahead of it is served (0: work-conserving)")
      ->capture_default_str();
  app.add_option("--request-receiver", o->request_receiver,
                 "who reads the request socket of a udpm URL: 'direct' (the dispatch thread, many datagrams a "
                 "system call) or 'lcm' (LCM's receive thread, handed over through its pipe)")
      ->check(CLI::IsMember({"direct", "lcm"}))
      ->capture_default_str();
  cli::AddThreadsOption(app, &o->threads);
  app.add_option("--server-id", c.server_id, "names this server in its status (default: host:pid)");
  app.add_option("--auth-key-file", o->auth_key_file, "answer only requests sealed with this key (docs/security.md)");
  app.add_option("--auth-window-ms", o->auth_window_ms, "how old a sealed request may be")->capture_default_str();
  app.add_option("--metrics-port", o->metrics_port,
                 "serve Prometheus metrics on this port (0: any free port, printed at start; default: none)");
  app.add_option("--metrics-address", o->metrics_address, "the metrics endpoint's address")->capture_default_str();
}

// the receive buffer the kernel really granted the request socket (LCM does not say), for the
// status message and the clients' piece size, and a warning when it cannot hold a typical
// large request (4096 rows of the widest model) or is below what the URL asked for
void CheckReceiveBuffer(const Options& o, const ModelStore& models, RewardServer& server, std::ostream& err) {
  const int port = protocol::UdpmPort(o.url);
  const std::optional<int64_t> got = protocol::BoundUdpReceiveBuffer(port);
  if (!got) return;  // not udpm, or no socket yet: the status says 0 (unknown)
  const int64_t largest = protocol::LargestMessageFor(*got);
  server.SetReceiveBuffer(*got, largest);
  int widest = 0;
  for (const auto& held : models.Snapshot())
    widest = std::max(widest, held.model->info().obs_dim + held.model->info().act_dim);
  const int64_t typical = int64_t{4096} * widest * 8 + 256;
  std::string warning = protocol::ReceiveBufferWarning("reward_server", o.url, *got, typical);
  const int64_t asked = protocol::RequestedRecvBufBytes(o.url);
  if (warning.empty() && asked > 0 && *got < asked)
    warning = "reward_server: warning: the URL asks for recv_buf_size=" + std::to_string(asked) +
              " but the kernel granted " + std::to_string(*got / 2) + " (SO_RCVBUF " + std::to_string(*got) +
              "): net.core.rmem_max is " + std::to_string(protocol::KernelRmemMax()) +
              "; raise it with 'sysctl -w net.core.rmem_max=" + std::to_string(asked) + "'";
  LogLine(err) << "reward_server: event=receive_buffer so_rcvbuf=" << *got
               << " max_request_bytes=" << largest;
  if (!warning.empty()) LogLine(err) << warning;
}

// the configuration, checked before anything is loaded
ServerConfig ConfigFrom(Options& o) {
  ServerConfig config = o.config;
  o.url = protocol::ResolveLcmUrl(o.url);
  if (o.reply_url.empty()) o.reply_url = protocol::ReplyUrlFor(o.url);
  config.request_url = o.url;
  config.reply_url = o.reply_url;
  config.direct_receive = o.request_receiver == "direct" && protocol::UdpmPort(o.url) > 0;
  EVB_THROW_UNLESS(config.max_reply_ports >= 1 && config.max_reply_ports <= 65535,
                   "--max-reply-ports must be in [1, 65535], got " << config.max_reply_ports);
  config.auth_window = std::chrono::milliseconds(o.auth_window_ms);
  EVB_THROW_UNLESS(config.auth_window.count() > 0, "--auth-window-ms must be positive");
  if (!o.auth_key_file.empty())
    config.auth_key = std::make_shared<const protocol::AuthKey>(protocol::AuthKey::FromFile(o.auth_key_file));
  EVB_THROW_UNLESS(config.limits.max_rows > 0 && config.limits.max_rows <= (1 << 24),
                   "--max-rows must be in [1, 16777216], got " << config.limits.max_rows);
  EVB_THROW_UNLESS(config.max_in_flight > 0, "--max-in-flight must be positive, got " << config.max_in_flight);
  EVB_THROW_UNLESS(config.max_queued_rows >= config.limits.max_rows,
                   "--max-queued-rows " << config.max_queued_rows << " is below --max-rows "
                                        << config.limits.max_rows << ": a largest request could never be admitted");
  EVB_THROW_UNLESS(config.batching.scheduling.tenant_max_rows >= config.limits.max_rows,
                   "--client-max-rows " << config.batching.scheduling.tenant_max_rows << " is below --max-rows "
                                        << config.limits.max_rows << ": a largest request could never be admitted");
  EVB_THROW_UNLESS(config.status_period_ms >= 0,
                   "--status-period-ms must be >= 0, got " << config.status_period_ms);
  for (const std::string* channel : {&config.request_channel, &config.status_channel})
    EVB_THROW_UNLESS(!channel->empty() && channel->size() <= 63,
                     "channel name '" << *channel << "' must have 1-63 characters (LCM's limit)");
  EVB_THROW_UNLESS(!config.reply_prefix.empty() &&
                       config.reply_prefix.size() <= static_cast<size_t>(protocol::kMaxReplyPrefixLength),
                   "--reply-prefix '" << config.reply_prefix << "' must have 1-" << protocol::kMaxReplyPrefixLength
                                      << " characters (a client id of up to " << protocol::kMaxClientIdLength
                                      << " follows it)");
  return config;
}

// the (NAME, PATH) of every --model
std::vector<std::pair<std::string, std::string>> ModelSpecs(const std::vector<std::string>& specs) {
  EVB_THROW_UNLESS(!specs.empty(), "no model given: --model NAME=PATH (a file from reward_fit)");
  std::vector<std::pair<std::string, std::string>> out;
  for (const std::string& spec : specs) {
    const auto eq = spec.find('=');
    EVB_THROW_UNLESS(eq != std::string::npos && eq > 0 && eq + 1 < spec.size(),
                     "--model " << spec << " is not NAME=PATH");
    out.emplace_back(spec.substr(0, eq), spec.substr(eq + 1));
  }
  return out;
}

// fail fast: every model loads before anything listens
void LoadModels(const std::vector<std::pair<std::string, std::string>>& specs, ModelStore* models,
                std::ostream& err) {
  for (const auto& [name, path] : specs) {
    models->Load(name, path);
    const auto m = models->Find(name);
    LogLine(err) << "reward_server: event=model name=" << name << " path=" << path
                 << " estimator=" << m->estimator().kind() << " obs_dim=" << m->info().obs_dim
                 << " act_dim=" << m->info().act_dim << " tau=" << m->transform().tau
                 << " precision=" << PrecisionName(m->precision());
  }
}

// signals go to a sigwait loop in this thread, not to handlers
sigset_t BlockSignals() {
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  return signals;
}

void LogStart(const Options& o, const ServerConfig& config, std::ostream& err) {
  LogLine(err) << "reward_server: event=start url=" << o.url << " reply_url=" << o.reply_url
               << " request_channel=" << config.request_channel << " reply_prefix=" << config.reply_prefix
               << " status_channel=" << config.status_channel
               << " status_period_ms=" << config.status_period_ms << " max_rows=" << config.limits.max_rows
               << " max_in_flight=" << config.max_in_flight << " max_queued_rows=" << config.max_queued_rows
               << " batch_rows=" << config.batching.max_batch_rows
               << " batch_delay_us=" << config.batching.max_queue_delay_us
               << " batch_workers=" << config.batching.workers
               << " max_batch_ms=" << config.batching.max_batch_ms
               << " client_max_in_flight=" << config.batching.scheduling.tenant_max_in_flight
               << " client_max_rows=" << config.batching.scheduling.tenant_max_rows
               << " quantum_rows=" << config.batching.scheduling.quantum_rows
               << " anticipation_us=" << config.batching.scheduling.anticipation_us
               << " scoring_nice=" << config.batching.scoring_nice
               << " tbb_threads=" << tbb::this_task_arena::max_concurrency();
}

// serves until SIGTERM or SIGINT; SIGHUP reloads every model file
void ServeUntilStopped(sigset_t signals, ModelStore& models, std::ostream& err) {
  for (;;) {
    int sig = 0;
    sigwait(&signals, &sig);
    if (sig != SIGHUP) return;
    const auto failures = models.ReloadAll();
    for (const auto& f : failures)
      LogLine(err) << "reward_server: event=error kind=reload detail=\"" << f << "\"";
    LogLine(err) << "reward_server: event=reload failed=" << failures.size();
  }
}

void LogStop(const ServerCounters& c, std::ostream& err) {
  // every counter of the table, in its order (protocol/server_counters.h)
  LogLine(err) << "reward_server: event=stop " << protocol::FormatCounters(c);
}

}  // namespace

int RunRewardServer(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  CLI::App app(kAbout, "reward_server");
  Options o;
  AddOptions(app, &o);
  return cli::RunTool(app, argc, argv, out, err, [&] {
    const auto specs = ModelSpecs(o.model_specs);
    const ServerConfig config = ConfigFrom(o);
    const auto thread_limit = cli::LimitThreads(o.threads);  // held while serving
    ModelStore models;
    LoadModels(specs, &models, err);
    if (config.auth_key)
      LogLine(err) << "reward_server: event=auth key_id=" << config.auth_key->IdHex()
                   << " window_ms=" << config.auth_window.count() << " (only sealed requests are answered)";

    const sigset_t signals = BlockSignals();
    lcm::LCM lcm(o.url);
    EVB_THROW_UNLESS(lcm.good(), protocol::LcmOpenError(o.url));
    // replies and status are only sent: the host need not receive the reply group's traffic
    RewardServer server(lcm, protocol::OpenPublisher(o.reply_url), models, config);
    server.Start();
    LogStart(o, config, err);
    CheckReceiveBuffer(o, models, server, err);
    std::unique_ptr<MetricsEndpoint> metrics;
    if (o.metrics_port >= 0) {
      metrics = std::make_unique<MetricsEndpoint>(o.metrics_address, o.metrics_port, [&] { return server.Metrics(); });
      LogLine(err) << "reward_server: event=metrics url=http://" << o.metrics_address << ":"
                   << metrics->port() << "/metrics";
    }
    ServeUntilStopped(signals, models, err);
    server.Stop();
    LogStop(server.counters(), err);
    return 0;
  });
}

}  // namespace evb::server

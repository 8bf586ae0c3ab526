#include "server/server_app.h"

#include <pthread.h>
#include <signal.h>
#include <tbb/task_arena.h>

#include <cstdlib>
#include <sstream>

#include "core/base/check.h"
#include "protocol/endpoints.h"
#include "server/reward_server.h"
#include "tools/cli/args.h"

namespace evb::server {

namespace {
constexpr const char* kUsage =
    "usage: reward_server --model NAME=PATH [--model NAME=PATH ...] [--lcm-url URL] [--reply-lcm-url URL]\n"
    "                     [--request-channel C] [--reply-prefix P] [--status-channel C] [--status-period-ms "
    "N]\n"
    "                     [--max-rows N] [--max-in-flight N] [--max-queued-rows N]\n"
    "                     [--batch-rows N] [--batch-delay-us N] [--batch-workers N] [--threads N]\n"
    "                     [--server-id ID] [--auth-key-file PATH] [--auth-window-ms MS]\n"
    "Defaults and meaning: docs/server.md.\n"
    "SIGTERM / SIGINT: drain in-flight requests and exit 0. SIGHUP: reload every model file.\n";
}  // namespace

int RunRewardServer(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  try {
    // --model repeats, so it is taken out before the generic parser sees the rest
    std::vector<std::pair<std::string, std::string>> model_specs;
    std::vector<const char*> rest{argv[0]};
    for (int i = 1; i < argc; ++i) {
      if (std::string(argv[i]) == "--model") {
        EVB_THROW_UNLESS(i + 1 < argc, "--model needs NAME=PATH");
        const std::string spec = argv[++i];
        const auto eq = spec.find('=');
        EVB_THROW_UNLESS(eq != std::string::npos && eq > 0 && eq + 1 < spec.size(),
                         "--model " << spec << " is not NAME=PATH");
        model_specs.emplace_back(spec.substr(0, eq), spec.substr(eq + 1));
      } else {
        rest.push_back(argv[i]);
      }
    }
    tools::Args args(static_cast<int>(rest.size()), rest.data());
    if (args.TakeFlag("help")) {
      out << kUsage;
      return 0;
    }
    EVB_THROW_UNLESS(!model_specs.empty(), "no model given: --model NAME=PATH (a file from reward_fit)");
    ServerConfig config;
    const std::string url = protocol::ResolveLcmUrl(args.TakeString("lcm-url", ""));
    const std::string reply_url = args.TakeString("reply-lcm-url", protocol::ReplyUrlFor(url));
    config.request_channel = args.TakeString("request-channel", config.request_channel);
    config.reply_prefix = args.TakeString("reply-prefix", config.reply_prefix);
    config.status_channel = args.TakeString("status-channel", config.status_channel);
    config.status_period_ms = static_cast<int>(args.TakeInt("status-period-ms", config.status_period_ms));
    config.limits.max_rows = static_cast<int32_t>(args.TakeInt("max-rows", config.limits.max_rows));
    config.max_in_flight = static_cast<int>(args.TakeInt("max-in-flight", config.max_in_flight));
    config.max_queued_rows = args.TakeInt("max-queued-rows", config.max_queued_rows);
    config.batching.max_batch_rows =
        static_cast<int>(args.TakeInt("batch-rows", config.batching.max_batch_rows));
    config.batching.max_queue_delay_us =
        static_cast<int>(args.TakeInt("batch-delay-us", config.batching.max_queue_delay_us));
    config.batching.workers = static_cast<int>(args.TakeInt("batch-workers", config.batching.workers));
    config.server_id = args.TakeString("server-id", "");
    const std::string key_file = args.TakeString("auth-key-file", "");
    config.auth_window =
        std::chrono::milliseconds(args.TakeInt("auth-window-ms", config.auth_window.count()));
    EVB_THROW_UNLESS(config.auth_window.count() > 0, "--auth-window-ms must be positive");
    if (!key_file.empty())
      config.auth_key = std::make_shared<const protocol::AuthKey>(protocol::AuthKey::FromFile(key_file));
    const auto thread_limit = args.TakeThreadLimit();  // held while serving
    EVB_THROW_UNLESS(config.limits.max_rows > 0 && config.limits.max_rows <= (1 << 24),
                     "--max-rows must be in [1, 16777216], got " << config.limits.max_rows);
    EVB_THROW_UNLESS(config.max_in_flight > 0,
                     "--max-in-flight must be positive, got " << config.max_in_flight);
    EVB_THROW_UNLESS(config.max_queued_rows >= config.limits.max_rows,
                     "--max-queued-rows " << config.max_queued_rows << " is below --max-rows "
                                          << config.limits.max_rows
                                          << ": a largest request could never be admitted");
    EVB_THROW_UNLESS(config.status_period_ms >= 0,
                     "--status-period-ms must be >= 0, got " << config.status_period_ms);
    for (const std::string* channel : {&config.request_channel, &config.status_channel})
      EVB_THROW_UNLESS(!channel->empty() && channel->size() <= 63,
                       "channel name '" << *channel << "' must have 1-63 characters (LCM's limit)");
    EVB_THROW_UNLESS(!config.reply_prefix.empty() &&
                         config.reply_prefix.size() <= static_cast<size_t>(protocol::kMaxReplyPrefixLength),
                     "--reply-prefix '"
                         << config.reply_prefix << "' must have 1-" << protocol::kMaxReplyPrefixLength
                         << " characters (a client id of up to " << protocol::kMaxClientIdLength
                         << " follows it)");
    args.RejectRest("reward_server");

    // fail fast: every model loads before anything listens
    ModelStore models;
    for (const auto& [name, path] : model_specs) {
      models.Load(name, path);
      const auto m = models.Find(name);
      err << "reward_server: event=model name=" << name << " path=" << path
          << " estimator=" << m->estimator().kind() << " obs_dim=" << m->info().obs_dim
          << " act_dim=" << m->info().act_dim << " tau=" << m->transform().tau << "\n";
    }

    if (config.auth_key)
      err << "reward_server: event=auth key_id=" << config.auth_key->IdHex()
          << " window_ms=" << config.auth_window.count() << " (only sealed requests are answered)\n";

    // signals go to a sigwait loop in this thread, not to handlers
    sigset_t signals;
    sigemptyset(&signals);
    sigaddset(&signals, SIGTERM);
    sigaddset(&signals, SIGINT);
    sigaddset(&signals, SIGHUP);
    pthread_sigmask(SIG_BLOCK, &signals, nullptr);

    lcm::LCM lcm(url);
    EVB_THROW_UNLESS(lcm.good(), protocol::LcmOpenError(url));
    lcm::LCM reply_lcm(reply_url);
    EVB_THROW_UNLESS(reply_lcm.good(), protocol::LcmOpenError(reply_url) << " for replies");
    RewardServer server(lcm, reply_lcm, models, config);
    server.Start();
    err << "reward_server: event=start url=" << url << " reply_url=" << reply_url
        << " request_channel=" << config.request_channel << " reply_prefix=" << config.reply_prefix
        << " status_channel=" << config.status_channel << " status_period_ms=" << config.status_period_ms
        << " max_rows=" << config.limits.max_rows << " max_in_flight=" << config.max_in_flight
        << " max_queued_rows=" << config.max_queued_rows << " batch_rows=" << config.batching.max_batch_rows
        << " batch_delay_us=" << config.batching.max_queue_delay_us
        << " batch_workers=" << config.batching.workers
        << " tbb_threads=" << tbb::this_task_arena::max_concurrency() << std::endl;
    for (;;) {
      int sig = 0;
      sigwait(&signals, &sig);
      if (sig == SIGHUP) {
        const auto failures = models.ReloadAll();
        for (const auto& f : failures)
          err << "reward_server: event=error kind=reload detail=\"" << f << "\"\n";
        err << "reward_server: event=reload failed=" << failures.size() << std::endl;
        continue;
      }
      break;
    }
    server.Stop();
    const ServerCounters c = server.counters();
    err << "reward_server: event=stop requests=" << c.requests << " replies_ok=" << c.replies_ok
        << " rows=" << c.rows << " batches=" << c.batches << " rejected_overloaded=" << c.rejected_overloaded
        << " duplicate_requests=" << c.duplicate_requests << " decode_errors=" << c.decode_errors
        << " client_id_errors=" << c.client_id_errors << " bad_request=" << c.bad_request
        << " unknown_model=" << c.unknown_model << " too_large=" << c.too_large
        << " internal_errors=" << c.internal_errors << " publish_errors=" << c.publish_errors
        << " auth_rejected=" << c.auth_rejected << std::endl;
    return 0;
  } catch (const InputError& e) {
    err << "reward_server: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    err << "reward_server: internal error: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace evb::server

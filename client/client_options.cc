#include "client/client_options.h"

#include "core/base/check.h"

namespace evb::tools {

void AddClientOptions(CLI::App& app, ClientOptions* o, int default_in_flight,
                      std::chrono::milliseconds default_deadline) {
  const std::string group = "Connection";
  client::ClientConfig& c = o->config;
  c.max_in_flight = default_in_flight;
  o->deadline_ms = default_deadline.count();
  o->retry_ms = c.retry_interval.count();
  o->auth_window_ms = c.auth_window.count();
  app.add_option("--lcm-url", c.lcm_url,
                 "the server's request URL (default: LCM_DEFAULT_URL, else the host-only default; "
                 "docs/protocol.md)")
      ->group(group);
  app.add_option("--reply-lcm-url", c.reply_lcm_url, "the reply URL (default: the request URL's port + 1)")
      ->group(group);
  app.add_option("--reply-port", c.reply_port,
                 "where the server sends this client's replies: -1 a free port of this host (its own), 0 the reply "
                 "URL (shared with every client), N the reply URL with port N")
      ->capture_default_str()
      ->group(group);
  app.add_option("--reply-group", c.reply_group,
                 "the multicast group of the reply port (default: the reply URL's); one per worker host keeps "
                 "other hosts' replies off this one (docs/scaling.md)")
      ->group(group);
  app.add_flag("--float32-rows", c.float32_rows,
               "send the rows in float32: half the request bytes, scores of the rows rounded to float32 "
               "(a server of protocol version 5 or later)")
      ->group(group);
  app.add_option("--request-channel", c.request_channel, "the server's request channel")
      ->capture_default_str()
      ->group(group);
  app.add_option("--reply-prefix", c.reply_prefix, "the server's reply channel prefix")
      ->capture_default_str()
      ->group(group);
  app.add_option("--client-id", c.client_id, "this client's id (default: unique per process)")->group(group);
  app.add_option("--priority", c.priority, "the server's class for these requests: 0 bulk, 1 evaluation, 2 interactive")
      ->capture_default_str()
      ->group(group);
  app.add_option("--group", c.group, "share the server's fair share with the clients naming the same group")
      ->group(group);
  app.add_option("--max-in-flight", c.max_in_flight, "requests in flight at most")
      ->capture_default_str()
      ->group(group);
  app.add_option("--deadline-ms", o->deadline_ms, "a request's deadline")->capture_default_str()->group(group);
  app.add_option("--retry-ms", o->retry_ms, "the first resend of an unanswered request, at least")
      ->capture_default_str()
      ->group(group);
  app.add_option("--auth-key-file", o->auth_key_file,
                 "seal requests with this key (a server started with the same key; docs/security.md)")
      ->group(group);
  app.add_option("--auth-window-ms", o->auth_window_ms, "how old a sealed reply may be")
      ->capture_default_str()
      ->group(group);
}

client::ClientConfig ClientOptions::Config() const {
  client::ClientConfig c = config;
  c.deadline = std::chrono::milliseconds(deadline_ms);
  c.retry_interval = std::chrono::milliseconds(retry_ms);
  if (c.max_retry_interval < c.retry_interval) c.max_retry_interval = c.retry_interval;
  c.auth_window = std::chrono::milliseconds(auth_window_ms);
  EVB_THROW_UNLESS(c.auth_window.count() > 0, "--auth-window-ms must be positive");
  if (!auth_key_file.empty())
    c.auth_key = std::make_shared<const protocol::AuthKey>(protocol::AuthKey::FromFile(auth_key_file));
  return c;
}

int ExitCodeFor(client::ScoreStatus status) {
  using client::ScoreStatus;
  switch (status) {
    case ScoreStatus::kOk:
      return 0;
    case ScoreStatus::kBadRequest:
    case ScoreStatus::kUnknownModel:
    case ScoreStatus::kTooLarge:
    case ScoreStatus::kInvalidArgument:
      return 2;
    case ScoreStatus::kDeadlineExceeded:
      return 3;
    default:
      return 1;
  }
}

}  // namespace evb::tools

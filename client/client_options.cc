#include "client/client_options.h"

#include "core/base/check.h"

namespace evb::tools {

client::ClientConfig TakeClientOptions(Args& args, int default_in_flight,
                                       std::chrono::milliseconds default_deadline) {
  client::ClientConfig c;
  c.lcm_url = args.TakeString("lcm-url", "");
  c.reply_lcm_url = args.TakeString("reply-lcm-url", "");
  c.request_channel = args.TakeString("request-channel", c.request_channel);
  c.reply_prefix = args.TakeString("reply-prefix", c.reply_prefix);
  c.client_id = args.TakeString("client-id", "");
  c.max_in_flight = static_cast<int>(args.TakeInt("max-in-flight", default_in_flight));
  c.deadline = std::chrono::milliseconds(args.TakeInt("deadline-ms", default_deadline.count()));
  c.retry_interval = std::chrono::milliseconds(args.TakeInt("retry-ms", c.retry_interval.count()));
  if (c.max_retry_interval < c.retry_interval) c.max_retry_interval = c.retry_interval;
  const std::string key_file = args.TakeString("auth-key-file", "");
  c.auth_window = std::chrono::milliseconds(args.TakeInt("auth-window-ms", c.auth_window.count()));
  EVB_THROW_UNLESS(c.auth_window.count() > 0, "--auth-window-ms must be positive");
  if (!key_file.empty())
    c.auth_key = std::make_shared<const protocol::AuthKey>(protocol::AuthKey::FromFile(key_file));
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

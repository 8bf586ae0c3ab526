#include "protocol/wire_decode.h"

#include "protocol/checked_decode.h"

namespace evb::protocol {

std::optional<evblcm::reward_reply> DecodeReply(const void* data, int64_t size, std::string* error) {
  // request_id, client_id, request_send_utime, status, error, server_utime, queue_us, compute_us,
  // rows, omega[rows], reward[rows]
  const auto walk = [](LcmLayoutWalker& w) {
    int32_t rows = 0;
    return w.Skip(8) && w.String() && w.Skip(8) && w.Skip(1) && w.String() && w.Skip(8) && w.Skip(4) &&
           w.Skip(4) && w.Int32(&rows) && rows >= 0 && w.Skip(int64_t{rows} * 8) && w.Skip(int64_t{rows} * 8);
  };
  return DecodeChecked<evblcm::reward_reply>(data, size, kMaxReplyBytes, "reward_reply", walk, error);
}

std::optional<evblcm::server_status> DecodeStatus(const void* data, int64_t size, std::string* error) {
  // utime, server_id, start_utime, stopping, num_models, models (name, estimator, obs_dim,
  // act_dim, tau, power, loads), 13 int64 counters, 4 int32, 5 doubles, auth_rejected, auth_key_id
  const auto walk = [](LcmLayoutWalker& w) {
    int32_t models = 0;
    if (!(w.Skip(8) && w.String() && w.Skip(8) && w.Skip(1) && w.Int32(&models) && models >= 0)) return false;
    for (int32_t m = 0; m < models; ++m)
      if (!(w.String() && w.String() && w.Skip(4 + 4 + 8 + 8 + 4))) return false;
    return w.Skip(13 * 8 + 4 * 4 + 5 * 8) && w.Skip(8) && w.String();
  };
  return DecodeChecked<evblcm::server_status>(data, size, kMaxReplyBytes, "server_status", walk, error);
}

}  // namespace evb::protocol

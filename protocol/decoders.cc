#include "protocol/decoders.h"

#include "protocol/checked_decode.h"

namespace evb::protocol {

// one instantiation per wire type, here, so users do not compile the layouts
template <typename Message>
std::optional<Message> Decode(const void* data, int64_t size, int64_t max_bytes, std::string* error) {
  return DecodeChecked<Message>(data, size, max_bytes, error);
}

// a request decodes as version 2, or as version 1 (an older client, recognised by its
// fingerprint): answered as bulk priority under its own client id
template <>
std::optional<evblcm::reward_request> Decode<evblcm::reward_request>(const void* data, int64_t size,
                                                                     int64_t max_bytes, std::string* error) {
  if (size >= 8) {
    uint64_t fingerprint = 0;
    for (int i = 0; i < 8; ++i) fingerprint = (fingerprint << 8) | static_cast<const uint8_t*>(data)[i];
    if (fingerprint == static_cast<uint64_t>(evblcm::reward_request_v1::getHash())) {
      std::optional<evblcm::reward_request_v1> v1 =
          DecodeChecked<evblcm::reward_request_v1>(data, size, max_bytes, error);
      if (!v1) return std::nullopt;
      evblcm::reward_request r;
      r.request_id = v1->request_id;
      r.client_id = std::move(v1->client_id);
      r.send_utime = v1->send_utime;
      r.deadline_us = v1->deadline_us;
      r.model = std::move(v1->model);
      r.rows = v1->rows;
      r.obs_dim = v1->obs_dim;
      r.act_dim = v1->act_dim;
      r.obs_len = v1->obs_len;
      r.obs = std::move(v1->obs);
      r.act_len = v1->act_len;
      r.act = std::move(v1->act);
      r.priority = 0;
      r.group = "";
      return r;
    }
  }
  return DecodeChecked<evblcm::reward_request>(data, size, max_bytes, error);
}
template std::optional<evblcm::reward_reply> Decode(const void*, int64_t, int64_t, std::string*);
template std::optional<evblcm::server_status> Decode(const void*, int64_t, int64_t, std::string*);
template std::optional<evblcm::policy_update> Decode(const void*, int64_t, int64_t, std::string*);
template std::optional<evblcm::rollout_batch> Decode(const void*, int64_t, int64_t, std::string*);

std::optional<evblcm::reward_request> DecodeRequest(const void* data, int64_t size, int64_t max_bytes,
                                                    std::string* error) {
  return Decode<evblcm::reward_request>(data, size, max_bytes, error);
}

std::optional<evblcm::reward_reply> DecodeReply(const void* data, int64_t size, std::string* error) {
  return Decode<evblcm::reward_reply>(data, size, kMaxMessageBytes, error);
}

std::optional<evblcm::server_status> DecodeStatus(const void* data, int64_t size, std::string* error) {
  return Decode<evblcm::server_status>(data, size, kMaxMessageBytes, error);
}

std::optional<evblcm::policy_update> DecodePolicyUpdate(const void* data, int64_t size, std::string* error) {
  return Decode<evblcm::policy_update>(data, size, kMaxMessageBytes, error);
}

std::optional<evblcm::rollout_batch> DecodeRolloutBatch(const void* data, int64_t size, std::string* error) {
  return Decode<evblcm::rollout_batch>(data, size, kMaxMessageBytes, error);
}

}  // namespace evb::protocol

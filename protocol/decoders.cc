#include "protocol/decoders.h"

#include "protocol/checked_decode.h"

namespace evb::protocol {

// one instantiation per wire type, here, so users do not compile the layouts
template <typename Message>
std::optional<Message> Decode(const void* data, int64_t size, int64_t max_bytes, std::string* error) {
  return DecodeChecked<Message>(data, size, max_bytes, error);
}

namespace {

uint64_t Fingerprint(const void* data) {
  uint64_t f = 0;
  for (int i = 0; i < 8; ++i) f = (f << 8) | static_cast<const uint8_t*>(data)[i];
  return f;
}

// the fields every version has, from an older version's message into the current one
template <typename Old>
evblcm::reward_request Upgrade(Old&& old) {
  evblcm::reward_request r;
  r.request_id = old.request_id;
  r.client_id = std::move(old.client_id);
  r.send_utime = old.send_utime;
  r.deadline_us = old.deadline_us;
  r.model = std::move(old.model);
  r.rows = old.rows;
  r.obs_dim = old.obs_dim;
  r.act_dim = old.act_dim;
  r.obs_len = old.obs_len;
  r.obs = std::move(old.obs);
  r.act_len = old.act_len;
  r.act = std::move(old.act);
  r.priority = 0;
  r.group = "";
  r.reply_port = 0;  // older clients listen on the server's reply URL
  r.reply_group = "";
  r.obs_f32_len = 0;  // and send float64 rows
  r.act_f32_len = 0;
  return r;
}

}  // namespace

// a request decodes as version 5, or as version 4, 3, 2 or 1 (an older client, recognised by its
// fingerprint; float64 rows): version 4 answered as it asks, 3 on its reply port of the reply
// URL's group, 2 and 1 on the server's reply URL; a version-1 request as bulk priority under its
// own client id
template <>
std::optional<evblcm::reward_request> Decode<evblcm::reward_request>(const void* data, int64_t size,
                                                                     int64_t max_bytes, std::string* error) {
  if (size >= 8) {
    const uint64_t fingerprint = Fingerprint(data);
    if (fingerprint == static_cast<uint64_t>(evblcm::reward_request_v4::getHash())) {
      std::optional<evblcm::reward_request_v4> v4 =
          DecodeChecked<evblcm::reward_request_v4>(data, size, max_bytes, error);
      if (!v4) return std::nullopt;
      const int8_t priority = v4->priority;
      const int32_t reply_port = v4->reply_port;
      std::string group = std::move(v4->group), reply_group = std::move(v4->reply_group);
      evblcm::reward_request r = Upgrade(std::move(*v4));
      r.priority = priority;
      r.group = std::move(group);
      r.reply_port = reply_port;
      r.reply_group = std::move(reply_group);
      return r;
    }
    if (fingerprint == static_cast<uint64_t>(evblcm::reward_request_v3::getHash())) {
      std::optional<evblcm::reward_request_v3> v3 =
          DecodeChecked<evblcm::reward_request_v3>(data, size, max_bytes, error);
      if (!v3) return std::nullopt;
      const int8_t priority = v3->priority;
      const int32_t reply_port = v3->reply_port;
      std::string group = std::move(v3->group);
      evblcm::reward_request r = Upgrade(std::move(*v3));
      r.priority = priority;
      r.group = std::move(group);
      r.reply_port = reply_port;
      return r;
    }
    if (fingerprint == static_cast<uint64_t>(evblcm::reward_request_v2::getHash())) {
      std::optional<evblcm::reward_request_v2> v2 =
          DecodeChecked<evblcm::reward_request_v2>(data, size, max_bytes, error);
      if (!v2) return std::nullopt;
      const int8_t priority = v2->priority;
      std::string group = std::move(v2->group);
      evblcm::reward_request r = Upgrade(std::move(*v2));
      r.priority = priority;
      r.group = std::move(group);
      return r;
    }
    if (fingerprint == static_cast<uint64_t>(evblcm::reward_request_v1::getHash())) {
      std::optional<evblcm::reward_request_v1> v1 =
          DecodeChecked<evblcm::reward_request_v1>(data, size, max_bytes, error);
      if (!v1) return std::nullopt;
      return Upgrade(std::move(*v1));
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

#include "protocol/decoders.h"

#include "protocol/checked_decode.h"

namespace evb::protocol {

// one instantiation per wire type, here, so users do not compile the layouts
template <typename Message>
std::optional<Message> Decode(const void* data, int64_t size, int64_t max_bytes, std::string* error) {
  return DecodeChecked<Message>(data, size, max_bytes, error);
}
template std::optional<evblcm::reward_request> Decode(const void*, int64_t, int64_t, std::string*);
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

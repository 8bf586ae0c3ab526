#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/model.h"
#include "evblcm/reward_reply.hpp"
#include "evblcm/reward_request.hpp"
#include "server/model_store.h"

namespace evb::server {

/// Hard caps on what one request may carry (checked before any allocation or math).
struct RequestLimits {
  int32_t max_rows = 65536;   ///< rows per request
  int32_t max_dim = 1024;     ///< obs_dim + act_dim
  int64_t max_bytes = 64 << 20;  ///< encoded message size (protocol::DecodeRequest's cap)
};

/// Outcome of validating a decoded request.
struct Validation {
  int8_t status = evblcm::reward_reply::STATUS_OK;
  std::string error;
  std::shared_ptr<const RewardModel> model;  ///< set when status is STATUS_OK
};

/// Everything checked before the math: size fields match their arrays, rows under the cap,
/// the model known, dimensions equal to the model's, every value finite (first bad one named).
Validation ValidateRequest(const evblcm::reward_request& request, const ModelStore& models,
                           const RequestLimits& limits);

/// Whether a request carries its rows in float32 (obs_f32, act_f32; version 5) instead of float64.
bool RowsInFloat32(const evblcm::reward_request& request);

/// Rows [begin, begin + n) of a validated request, [obs, act] widened to float64 whichever format
/// it carries them in, into rows (at row `at` on; rows has obs_dim + act_dim columns).
void CopyRequestRows(const evblcm::reward_request& request, Eigen::Index begin, Eigen::Index n, RowMatrix* rows,
                     Eigen::Index at);

/// A reply carrying the request's ids and an error status and reason (no rows).
evblcm::reward_reply ErrorReply(const evblcm::reward_request& request, int8_t status, const std::string& error);

/// Scores validated requests of one model as one batch (their rows stacked in order, one
/// RewardModel::Score call) and splits the result: one reply per request, in order, each with
/// that request's rows. Rows score bit-identically whatever they are batched with. Any exception
/// from the model makes every reply STATUS_INTERNAL_ERROR; nothing propagates.
std::vector<evblcm::reward_reply> ScoreBatch(const std::vector<const evblcm::reward_request*>& requests,
                                             const RewardModel& model);

/// ScoreBatch of one request.
evblcm::reward_reply ScoreRequest(const evblcm::reward_request& request, const RewardModel& model);

}  // namespace evb::server

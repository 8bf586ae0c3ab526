#pragma once

#include "evblcm/model_info.hpp"
#include "evblcm/policy_update.hpp"
#include "evblcm/reward_reply.hpp"
#include "evblcm/reward_request.hpp"
#include "evblcm/reward_request_v1.hpp"
#include "evblcm/reward_request_v2.hpp"
#include "evblcm/reward_request_v3.hpp"
#include "evblcm/reward_request_v4.hpp"
#include "evblcm/tenant_status.hpp"
#include "evblcm/rollout_batch.hpp"
#include "evblcm/server_status.hpp"
#include "protocol/lcm_layout.h"

// The field order of every wire type (lcmtypes/*.lcm), for the checked decoders and for
// LcmFieldOffset. Sizes come from the members' types; tests/protocol/message_layouts_test.cc holds
// each list to lcm-gen's encoding, so a field added, moved or retyped in a .lcm file fails there
// until its list here follows.

namespace evb::protocol {

template <>
struct LcmLayoutOf<evblcm::reward_request> {
  using M = evblcm::reward_request;
  static constexpr LcmField<M> kFields[] = {
      EVB_LCM_SCALAR(M, request_id),  EVB_LCM_STRING(M, client_id), EVB_LCM_SCALAR(M, send_utime),
      EVB_LCM_SCALAR(M, deadline_us), EVB_LCM_STRING(M, model),     EVB_LCM_SCALAR(M, rows),
      EVB_LCM_SCALAR(M, obs_dim),     EVB_LCM_SCALAR(M, act_dim),   EVB_LCM_SCALAR(M, obs_len),
      EVB_LCM_ARRAY(M, obs, obs_len), EVB_LCM_SCALAR(M, act_len),   EVB_LCM_ARRAY(M, act, act_len),
      EVB_LCM_SCALAR(M, priority),    EVB_LCM_STRING(M, group),     EVB_LCM_SCALAR(M, reply_port),
      EVB_LCM_STRING(M, reply_group), EVB_LCM_SCALAR(M, obs_f32_len), EVB_LCM_ARRAY(M, obs_f32, obs_f32_len),
      EVB_LCM_SCALAR(M, act_f32_len), EVB_LCM_ARRAY(M, act_f32, act_f32_len),
  };
};

template <>
struct LcmLayoutOf<evblcm::reward_request_v4> {
  using M = evblcm::reward_request_v4;
  static constexpr LcmField<M> kFields[] = {
      EVB_LCM_SCALAR(M, request_id),  EVB_LCM_STRING(M, client_id), EVB_LCM_SCALAR(M, send_utime),
      EVB_LCM_SCALAR(M, deadline_us), EVB_LCM_STRING(M, model),     EVB_LCM_SCALAR(M, rows),
      EVB_LCM_SCALAR(M, obs_dim),     EVB_LCM_SCALAR(M, act_dim),   EVB_LCM_SCALAR(M, obs_len),
      EVB_LCM_ARRAY(M, obs, obs_len), EVB_LCM_SCALAR(M, act_len),   EVB_LCM_ARRAY(M, act, act_len),
      EVB_LCM_SCALAR(M, priority),    EVB_LCM_STRING(M, group),     EVB_LCM_SCALAR(M, reply_port),
      EVB_LCM_STRING(M, reply_group),
  };
};

template <>
struct LcmLayoutOf<evblcm::reward_request_v3> {
  using M = evblcm::reward_request_v3;
  static constexpr LcmField<M> kFields[] = {
      EVB_LCM_SCALAR(M, request_id),  EVB_LCM_STRING(M, client_id), EVB_LCM_SCALAR(M, send_utime),
      EVB_LCM_SCALAR(M, deadline_us), EVB_LCM_STRING(M, model),     EVB_LCM_SCALAR(M, rows),
      EVB_LCM_SCALAR(M, obs_dim),     EVB_LCM_SCALAR(M, act_dim),   EVB_LCM_SCALAR(M, obs_len),
      EVB_LCM_ARRAY(M, obs, obs_len), EVB_LCM_SCALAR(M, act_len),   EVB_LCM_ARRAY(M, act, act_len),
      EVB_LCM_SCALAR(M, priority),    EVB_LCM_STRING(M, group),     EVB_LCM_SCALAR(M, reply_port),
  };
};

template <>
struct LcmLayoutOf<evblcm::reward_request_v2> {
  using M = evblcm::reward_request_v2;
  static constexpr LcmField<M> kFields[] = {
      EVB_LCM_SCALAR(M, request_id),  EVB_LCM_STRING(M, client_id), EVB_LCM_SCALAR(M, send_utime),
      EVB_LCM_SCALAR(M, deadline_us), EVB_LCM_STRING(M, model),     EVB_LCM_SCALAR(M, rows),
      EVB_LCM_SCALAR(M, obs_dim),     EVB_LCM_SCALAR(M, act_dim),   EVB_LCM_SCALAR(M, obs_len),
      EVB_LCM_ARRAY(M, obs, obs_len), EVB_LCM_SCALAR(M, act_len),   EVB_LCM_ARRAY(M, act, act_len),
      EVB_LCM_SCALAR(M, priority),    EVB_LCM_STRING(M, group),
  };
};

template <>
struct LcmLayoutOf<evblcm::reward_request_v1> {
  using M = evblcm::reward_request_v1;
  static constexpr LcmField<M> kFields[] = {
      EVB_LCM_SCALAR(M, request_id),  EVB_LCM_STRING(M, client_id), EVB_LCM_SCALAR(M, send_utime),
      EVB_LCM_SCALAR(M, deadline_us), EVB_LCM_STRING(M, model),     EVB_LCM_SCALAR(M, rows),
      EVB_LCM_SCALAR(M, obs_dim),     EVB_LCM_SCALAR(M, act_dim),   EVB_LCM_SCALAR(M, obs_len),
      EVB_LCM_ARRAY(M, obs, obs_len), EVB_LCM_SCALAR(M, act_len),   EVB_LCM_ARRAY(M, act, act_len),
  };
};

template <>
struct LcmLayoutOf<evblcm::reward_reply> {
  using M = evblcm::reward_reply;
  static constexpr LcmField<M> kFields[] = {
      EVB_LCM_SCALAR(M, request_id), EVB_LCM_STRING(M, client_id),   EVB_LCM_SCALAR(M, request_send_utime),
      EVB_LCM_SCALAR(M, status),     EVB_LCM_STRING(M, error),       EVB_LCM_SCALAR(M, server_utime),
      EVB_LCM_SCALAR(M, queue_us),   EVB_LCM_SCALAR(M, compute_us),  EVB_LCM_SCALAR(M, rows),
      EVB_LCM_ARRAY(M, omega, rows), EVB_LCM_ARRAY(M, reward, rows),
  };
};

template <>
struct LcmLayoutOf<evblcm::model_info> {
  using M = evblcm::model_info;
  static constexpr LcmField<M> kFields[] = {
      EVB_LCM_STRING(M, name),    EVB_LCM_STRING(M, estimator), EVB_LCM_SCALAR(M, obs_dim),
      EVB_LCM_SCALAR(M, act_dim), EVB_LCM_SCALAR(M, tau),       EVB_LCM_SCALAR(M, power),
      EVB_LCM_SCALAR(M, loads),   EVB_LCM_STRING(M, precision),
  };
};

template <>
struct LcmLayoutOf<evblcm::tenant_status> {
  using M = evblcm::tenant_status;
  static constexpr LcmField<M> kFields[] = {
      EVB_LCM_STRING(M, name),           EVB_LCM_SCALAR(M, requests),         EVB_LCM_SCALAR(M, rows),
      EVB_LCM_SCALAR(M, rejected),       EVB_LCM_SCALAR(M, deadline_expired), EVB_LCM_SCALAR(M, in_flight),
      EVB_LCM_SCALAR(M, latency_p50_us), EVB_LCM_SCALAR(M, latency_p99_us),
  };
};

template <>
struct LcmLayoutOf<evblcm::server_status> {
  using M = evblcm::server_status;
  static constexpr LcmField<M> kFields[] = {
      EVB_LCM_SCALAR(M, utime),
      EVB_LCM_STRING(M, server_id),
      EVB_LCM_SCALAR(M, start_utime),
      EVB_LCM_SCALAR(M, stopping),
      EVB_LCM_SCALAR(M, num_models),
      EVB_LCM_STRUCTS(M, models, num_models),
      EVB_LCM_SCALAR(M, requests),
      EVB_LCM_SCALAR(M, replies_ok),
      EVB_LCM_SCALAR(M, rows),
      EVB_LCM_SCALAR(M, batches),
      EVB_LCM_SCALAR(M, rejected_overloaded),
      EVB_LCM_SCALAR(M, deadline_expired),
      EVB_LCM_SCALAR(M, duplicate_requests),
      EVB_LCM_SCALAR(M, decode_errors),
      EVB_LCM_SCALAR(M, client_id_errors),
      EVB_LCM_SCALAR(M, bad_request),
      EVB_LCM_SCALAR(M, unknown_model),
      EVB_LCM_SCALAR(M, too_large),
      EVB_LCM_SCALAR(M, internal_errors),
      EVB_LCM_SCALAR(M, publish_errors),
      EVB_LCM_SCALAR(M, queue_depth),
      EVB_LCM_SCALAR(M, in_flight),
      EVB_LCM_SCALAR(M, max_in_flight),
      EVB_LCM_SCALAR(M, latency_window),
      EVB_LCM_SCALAR(M, latency_p50_us),
      EVB_LCM_SCALAR(M, latency_p90_us),
      EVB_LCM_SCALAR(M, latency_p99_us),
      EVB_LCM_SCALAR(M, latency_max_us),
      EVB_LCM_SCALAR(M, mean_batch_rows),
      EVB_LCM_SCALAR(M, auth_rejected),
      EVB_LCM_STRING(M, auth_key_id),
      EVB_LCM_SCALAR(M, protocol_version),
      EVB_LCM_SCALAR(M, recv_buf_bytes),
      EVB_LCM_SCALAR(M, max_request_bytes),
      EVB_LCM_SCALAR(M, num_tenants),
      EVB_LCM_STRUCTS(M, tenants, num_tenants),
  };
};

template <>
struct LcmLayoutOf<evblcm::policy_update> {
  using M = evblcm::policy_update;
  static constexpr LcmField<M> kFields[] = {
      EVB_LCM_STRING(M, learner_id),
      EVB_LCM_SCALAR(M, iteration),
      EVB_LCM_SCALAR(M, attempt),
      EVB_LCM_SCALAR(M, send_utime),
      EVB_LCM_STRING(M, env),
      EVB_LCM_STRING(M, model),
      EVB_LCM_SCALAR(M, num_workers),
      EVB_LCM_SCALAR(M, total_steps),
      EVB_LCM_SCALAR(M, seed),
      EVB_LCM_SCALAR(M, deterministic),
      EVB_LCM_SCALAR(M, reward_deadline_ms),
      EVB_LCM_SCALAR(M, num_missing),
      EVB_LCM_ARRAY(M, missing, num_missing),
      EVB_LCM_SCALAR(M, actor_len),
      EVB_LCM_ARRAY(M, actor, actor_len),
  };
};

template <>
struct LcmLayoutOf<evblcm::rollout_batch> {
  using M = evblcm::rollout_batch;
  static constexpr LcmField<M> kFields[] = {
      EVB_LCM_STRING(M, learner_id),
      EVB_LCM_SCALAR(M, iteration),
      EVB_LCM_SCALAR(M, worker_id),
      EVB_LCM_STRING(M, worker_instance),
      EVB_LCM_SCALAR(M, status),
      EVB_LCM_STRING(M, error),
      EVB_LCM_SCALAR(M, steps),
      EVB_LCM_SCALAR(M, obs_dim),
      EVB_LCM_SCALAR(M, act_dim),
      EVB_LCM_SCALAR(M, obs_len),
      EVB_LCM_ARRAY(M, obs, obs_len),
      EVB_LCM_SCALAR(M, act_len),
      EVB_LCM_ARRAY(M, act, act_len),
      EVB_LCM_SCALAR(M, env_act_len),
      EVB_LCM_ARRAY(M, env_act, env_act_len),
      EVB_LCM_SCALAR(M, true_reward_len),
      EVB_LCM_ARRAY(M, true_reward, true_reward_len),
      EVB_LCM_SCALAR(M, reward_len),
      EVB_LCM_ARRAY(M, reward, reward_len),
      EVB_LCM_SCALAR(M, flags_len),
      EVB_LCM_ARRAY(M, flags, flags_len),
      EVB_LCM_SCALAR(M, num_final),
      EVB_LCM_ARRAY(M, final_steps, num_final),
      EVB_LCM_SCALAR(M, final_obs_len),
      EVB_LCM_ARRAY(M, final_obs, final_obs_len),
      EVB_LCM_SCALAR(M, num_episodes),
      EVB_LCM_ARRAY(M, episode_returns, num_episodes),
      EVB_LCM_ARRAY(M, episode_lengths, num_episodes),
      EVB_LCM_SCALAR(M, worker_utime),
      EVB_LCM_SCALAR(M, collect_us),
      EVB_LCM_SCALAR(M, score_us),
      EVB_LCM_SCALAR(M, env_steps_per_second),
      EVB_LCM_SCALAR(M, reward_requests),
      EVB_LCM_SCALAR(M, client_sent),
      EVB_LCM_SCALAR(M, client_resent),
      EVB_LCM_SCALAR(M, client_deadline_exceeded),
      EVB_LCM_SCALAR(M, client_stale_replies),
  };
};

}  // namespace evb::protocol

#pragma once

#include <cstdint>
#include <string>

#include "core/base/types.h"
#include "evblcm/reward_request.hpp"

namespace evb::testing_support {

/// A reward_request carrying rows [first, first + rows) of obs and act, sizes filled in.
inline evblcm::reward_request MakeRequest(const RowMatrix& obs, const RowMatrix& act, int64_t id,
                                          const std::string& client_id, const std::string& model, int first,
                                          int rows) {
  evblcm::reward_request r;
  r.request_id = id;
  r.client_id = client_id;
  r.send_utime = 0;
  r.deadline_us = 0;
  r.priority = 0;
  r.group = "";
  r.reply_port = 0;
  r.model = model;
  r.rows = rows;
  r.obs_dim = static_cast<int32_t>(obs.cols());
  r.act_dim = static_cast<int32_t>(act.cols());
  const RowMatrix o = obs.middleRows(first, rows), a = act.middleRows(first, rows);
  r.obs.assign(o.data(), o.data() + o.size());
  r.act.assign(a.data(), a.data() + a.size());
  r.obs_len = static_cast<int32_t>(r.obs.size());
  r.act_len = static_cast<int32_t>(r.act.size());
  r.obs_f32_len = 0;
  r.act_f32_len = 0;
  return r;
}

/// The same request with its rows in float32 (version 5's obs_f32, act_f32), the float64 arrays empty.
inline evblcm::reward_request WithFloat32Rows(evblcm::reward_request r) {
  r.obs_f32.assign(r.obs.begin(), r.obs.end());
  r.act_f32.assign(r.act.begin(), r.act.end());
  r.obs.clear();
  r.act.clear();
  r.obs_len = r.act_len = 0;
  r.obs_f32_len = static_cast<int32_t>(r.obs_f32.size());
  r.act_f32_len = static_cast<int32_t>(r.act_f32.size());
  return r;
}

}  // namespace evb::testing_support

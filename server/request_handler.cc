#include "server/request_handler.h"

#include <cmath>
#include <cstring>
#include <sstream>

#include "core/base/check.h"
#include "protocol/endpoints.h"

namespace evb::server {

namespace {

using Reply = evblcm::reward_reply;

}  // namespace

Validation ValidateRequest(const evblcm::reward_request& r, const ModelStore& models,
                           const RequestLimits& limits) {
  Validation v;
  const auto fail = [&](int8_t status, const std::string& why) {
    v.status = status;
    v.error = why;
    v.model.reset();
    return v;
  };
  if (r.rows < 0 || r.obs_dim <= 0 || r.act_dim <= 0)
    return fail(Reply::STATUS_BAD_REQUEST,
                "rows " + std::to_string(r.rows) + ", obs_dim " + std::to_string(r.obs_dim) + ", act_dim " +
                    std::to_string(r.act_dim) + ": rows must be >= 0 and dimensions positive");
  if (r.priority < 0 || r.priority > 2)
    return fail(Reply::STATUS_BAD_REQUEST, "priority " + std::to_string(int{r.priority}) +
                                               " is not 0 (bulk), 1 (evaluation) or 2 (interactive)");
  if (r.reply_port < 0 || r.reply_port > 65535)
    return fail(Reply::STATUS_BAD_REQUEST, "reply_port " + std::to_string(r.reply_port) +
                                               " is not 0 (the server's reply URL) or a port 1-65535");
  if (!r.reply_group.empty()) {
    if (r.reply_port == 0)
      return fail(Reply::STATUS_BAD_REQUEST, "reply_group " + r.reply_group.substr(0, 40) +
                                                 " needs a reply_port (0 is the server's reply URL)");
    const std::string problem = protocol::MulticastGroupProblem(r.reply_group);
    if (!problem.empty()) return fail(Reply::STATUS_BAD_REQUEST, "reply_group " + problem);
  }
  if (!r.group.empty() && !protocol::ValidClientId(r.group))
    return fail(Reply::STATUS_BAD_REQUEST,
                "group '" + r.group.substr(0, 64) + "' must have 1-40 of [A-Za-z0-9_-] (or be empty)");
  if (r.rows > limits.max_rows)
    return fail(Reply::STATUS_TOO_LARGE, std::to_string(r.rows) + " rows exceed the server's cap of " +
                                             std::to_string(limits.max_rows) +
                                             " per request; split the batch");
  if (int64_t{r.obs_dim} + r.act_dim > limits.max_dim)
    return fail(Reply::STATUS_TOO_LARGE,
                "obs_dim + act_dim = " + std::to_string(int64_t{r.obs_dim} + r.act_dim) +
                    " exceeds the cap of " + std::to_string(limits.max_dim));
  // the rows come in float64 (obs, act) or, from version 5, in float32 (obs_f32, act_f32)
  const bool f32 = RowsInFloat32(r);
  if (f32 && (r.obs_len != 0 || r.act_len != 0))
    return fail(Reply::STATUS_BAD_REQUEST,
                "the rows are in float64 (obs_len " + std::to_string(r.obs_len) + ", act_len " +
                    std::to_string(r.act_len) + ") and in float32 (obs_f32_len " + std::to_string(r.obs_f32_len) +
                    ", act_f32_len " + std::to_string(r.act_f32_len) + "): a request carries one of them");
  const auto sized = [&](const std::string& name, int32_t len, size_t size, int32_t dim, const char* dim_name) {
    if (int64_t{len} == int64_t{r.rows} * dim && size == static_cast<size_t>(std::max(len, 0))) return std::string();
    return name + "_len " + std::to_string(len) + " is not rows * " + dim_name + " = " +
           std::to_string(int64_t{r.rows} * dim);
  };
  const std::string obs_problem = f32 ? sized("obs_f32", r.obs_f32_len, r.obs_f32.size(), r.obs_dim, "obs_dim")
                                      : sized("obs", r.obs_len, r.obs.size(), r.obs_dim, "obs_dim");
  if (!obs_problem.empty()) return fail(Reply::STATUS_BAD_REQUEST, obs_problem);
  const std::string act_problem = f32 ? sized("act_f32", r.act_f32_len, r.act_f32.size(), r.act_dim, "act_dim")
                                      : sized("act", r.act_len, r.act.size(), r.act_dim, "act_dim");
  if (!act_problem.empty()) return fail(Reply::STATUS_BAD_REQUEST, act_problem);
  auto model = models.Find(r.model);
  if (!model) {
    std::string known;
    for (const auto& n : models.Names()) known += (known.empty() ? "" : ", ") + n;
    return fail(Reply::STATUS_UNKNOWN_MODEL, "unknown model '" + r.model + "'; this server holds: " + known);
  }
  if (r.obs_dim != model->info().obs_dim || r.act_dim != model->info().act_dim)
    return fail(Reply::STATUS_BAD_REQUEST,
                "model '" + r.model + "' takes obs_dim " + std::to_string(model->info().obs_dim) +
                    " and act_dim " + std::to_string(model->info().act_dim) + ", the request has " +
                    std::to_string(r.obs_dim) + " and " + std::to_string(r.act_dim));
  const auto non_finite = [](const std::string& name, const auto& values, int32_t dim) {
    for (size_t i = 0; i < values.size(); ++i)
      if (!std::isfinite(values[i]))
        return name + " has a non-finite value at row " + std::to_string(i / dim) + ", column " +
               std::to_string(i % dim);
    return std::string();
  };
  std::string bad_value = f32 ? non_finite("obs_f32", r.obs_f32, r.obs_dim) : non_finite("obs", r.obs, r.obs_dim);
  if (bad_value.empty())
    bad_value = f32 ? non_finite("act_f32", r.act_f32, r.act_dim) : non_finite("act", r.act, r.act_dim);
  if (!bad_value.empty()) return fail(Reply::STATUS_BAD_REQUEST, bad_value);
  v.model = std::move(model);
  return v;
}

bool RowsInFloat32(const evblcm::reward_request& r) {
  return r.obs_f32_len != 0 || r.act_f32_len != 0 || !r.obs_f32.empty() || !r.act_f32.empty();
}

void CopyRequestRows(const evblcm::reward_request& r, Eigen::Index begin, Eigen::Index n, RowMatrix* rows,
                     Eigen::Index at) {
  const Eigen::Index obs_dim = r.obs_dim, act_dim = r.act_dim;
  EVB_DEMAND(rows->cols() == obs_dim + act_dim && begin >= 0 && begin + n <= r.rows && at + n <= rows->rows());
  if (RowsInFloat32(r)) {
    EVB_DEMAND(r.obs_f32.size() == static_cast<size_t>(r.rows * obs_dim) &&
               r.act_f32.size() == static_cast<size_t>(r.rows * act_dim));
    rows->block(at, 0, n, obs_dim) =
        Eigen::Map<const RowMatrixF>(r.obs_f32.data() + begin * obs_dim, n, obs_dim).cast<double>();
    rows->block(at, obs_dim, n, act_dim) =
        Eigen::Map<const RowMatrixF>(r.act_f32.data() + begin * act_dim, n, act_dim).cast<double>();
    return;
  }
  EVB_DEMAND(r.obs.size() == static_cast<size_t>(r.rows * obs_dim) &&
             r.act.size() == static_cast<size_t>(r.rows * act_dim));
  rows->block(at, 0, n, obs_dim) = Eigen::Map<const RowMatrix>(r.obs.data() + begin * obs_dim, n, obs_dim);
  rows->block(at, obs_dim, n, act_dim) = Eigen::Map<const RowMatrix>(r.act.data() + begin * act_dim, n, act_dim);
}

evblcm::reward_reply ErrorReply(const evblcm::reward_request& request, int8_t status,
                                const std::string& error) {
  Reply reply;
  reply.request_id = request.request_id;
  reply.client_id = request.client_id;
  reply.request_send_utime = request.send_utime;
  reply.status = status;
  reply.error = error;
  reply.server_utime = 0;
  reply.queue_us = 0;
  reply.compute_us = 0;
  reply.rows = 0;
  return reply;
}

std::vector<evblcm::reward_reply> ScoreBatch(const std::vector<const evblcm::reward_request*>& requests,
                                             const RewardModel& model) {
  std::vector<Reply> replies;
  replies.reserve(requests.size());
  int64_t total = 0;
  for (const auto* r : requests) {
    replies.push_back(ErrorReply(*r, Reply::STATUS_OK, ""));
    total += r->rows;
  }
  if (total == 0) return replies;
  try {
    // rows = [obs, act] of every request, stacked in request order
    const int obs_dim = model.info().obs_dim, act_dim = model.info().act_dim;
    RowMatrix rows(total, obs_dim + act_dim);
    Eigen::Index at = 0;
    for (const auto* r : requests) {
      const bool f32 = RowsInFloat32(*r);
      const size_t obs_values = f32 ? r->obs_f32.size() : r->obs.size();
      const size_t act_values = f32 ? r->act_f32.size() : r->act.size();
      EVB_THROW_UNLESS(r->obs_dim == obs_dim && r->act_dim == act_dim &&
                           obs_values == static_cast<size_t>(r->rows) * obs_dim &&
                           act_values == static_cast<size_t>(r->rows) * act_dim,
                       "request " << r->request_id << " was not validated against the model");
      CopyRequestRows(*r, 0, r->rows, &rows, at);
      at += r->rows;
    }
    Vector omega, reward;
    model.Score(rows, &omega, &reward);
    // split: each reply gets its own slice, in order
    at = 0;
    for (size_t k = 0; k < requests.size(); ++k) {
      const int n = requests[k]->rows;
      replies[k].rows = n;
      replies[k].omega.assign(omega.data() + at, omega.data() + at + n);
      replies[k].reward.assign(reward.data() + at, reward.data() + at + n);
      at += n;
    }
  } catch (const std::exception& e) {
    for (size_t k = 0; k < requests.size(); ++k)
      replies[k] =
          ErrorReply(*requests[k], Reply::STATUS_INTERNAL_ERROR, std::string("scoring failed: ") + e.what());
  }
  return replies;
}

evblcm::reward_reply ScoreRequest(const evblcm::reward_request& r, const RewardModel& model) {
  return ScoreBatch({&r}, model).front();
}

}  // namespace evb::server

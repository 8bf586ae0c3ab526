#include "learning/learner/rollout_pool.h"

#include <algorithm>

#include "core/base/check.h"
#include "core/base/serialize.h"
#include "learning/workers/wire.h"
#include "protocol/channel.h"
#include "protocol/endpoints.h"

namespace evb::learner {

namespace {

using Clock = std::chrono::steady_clock;
using Batch = evblcm::rollout_batch;

int64_t NowMicros() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace

RolloutPool::RolloutPool(std::shared_ptr<lcm::LCM> policy_lcm, std::shared_ptr<lcm::LCM> batch_lcm,
                         PoolConfig config, std::ostream* log)
    : policy_lcm_(std::move(policy_lcm)),
      batch_lcm_(std::move(batch_lcm)),
      config_(std::move(config)),
      log_(log) {
  EVB_THROW_UNLESS(policy_lcm_ && batch_lcm_, "a rollout pool needs two LCM instances (or one twice)");
  EVB_THROW_UNLESS(config_.num_workers >= 1, "--workers must be at least 1, got " << config_.num_workers);
  EVB_THROW_UNLESS(config_.total_steps >= config_.num_workers,
                   config_.total_steps << " steps per iteration cannot be split over " << config_.num_workers
                                       << " workers");
  EVB_THROW_UNLESS(!config_.env.empty() && !config_.model.empty(),
                   "a rollout pool needs an environment and a model");
  EVB_THROW_UNLESS(config_.deadline.count() > 0 && config_.rerequest_interval.count() > 0 &&
                       config_.reward_deadline.count() > 0,
                   "the pool's deadlines and re-request interval must be positive");
  if (config_.learner_id.empty()) config_.learner_id = protocol::MakeClientId("learner");
  // with a key, updates are sealed (a re-request anew) and only sealed batches looked at
  channels_ = std::make_unique<workers::RolloutChannels>(*policy_lcm_, config_.policy_channel, *batch_lcm_,
                                                         config_.batch_channel, config_.auth_key,
                                                         config_.auth_window);
  // bounded by the workers; LCM's silent drop costs a re-request (capacity 0: unbounded)
  channels_->batches.Subscribe([this](evblcm::rollout_batch&& b) { OnBatch(std::move(b)); },
                               [this](const protocol::Rejection& r) { OnRejected(r); }, 0);
  pump_ = [lcm = batch_lcm_](std::chrono::milliseconds wait) {
    lcm->handleTimeout(static_cast<int>(wait.count()));
  };
}

RolloutPool::~RolloutPool() = default;

PoolCounters RolloutPool::counters() const {
  PoolCounters c = counters_;
  const protocol::ChannelCounters ch = channels_->batches.counters();
  c.auth_rejected = ch.auth_rejected;
  c.decode_errors = ch.decode_errors + ch.handler_errors;  // a handler failure discards the batch
  return c;
}

void RolloutPool::Log(const std::string& line) {
  if (log_) *log_ << "rollout_pool: " << line << std::endl;
}

void RolloutPool::Publish(int attempt, const std::vector<int32_t>& missing) {
  evblcm::policy_update u{};  // value-initialised: lcm-gen leaves scalars undefined
  u.learner_id = config_.learner_id;
  u.iteration = iteration_;
  u.attempt = attempt;
  u.send_utime = NowMicros();
  u.env = config_.env;
  u.model = config_.model;
  u.num_workers = config_.num_workers;
  u.total_steps = config_.total_steps;
  u.seed = static_cast<int64_t>(config_.seed);
  u.deterministic = config_.deterministic ? 1 : 0;
  u.reward_deadline_ms = static_cast<int32_t>(config_.reward_deadline.count());
  u.missing = missing;
  u.num_missing = static_cast<int32_t>(missing.size());
  u.actor = actor_;
  u.actor_len = static_cast<int32_t>(actor_.size());
  channels_->updates.Publish(u);  // a re-request: sealed anew
  ++(attempt == 0 ? counters_.published : counters_.republished);
}

void RolloutPool::OnRejected(const protocol::Rejection& r) {
  if (r.kind == protocol::RejectKind::kAuth)
    Log("event=discard kind=auth detail=" + r.detail);
  else
    Log(std::string("event=discard kind=") + protocol::RejectKindName(r.kind) + " detail=\"" + r.detail +
        "\"");
}

void RolloutPool::OnBatch(evblcm::rollout_batch&& m) {
  // inside the batch channel's guard: what throws here is counted and logged as a handler error
  const std::string what =
      "worker " + std::to_string(m.worker_id) + " iteration " + std::to_string(m.iteration);
  if (m.learner_id != config_.learner_id) {
    ++counters_.foreign;  // another learner's traffic on the same port
    return;
  }
  if (m.iteration != iteration_) {
    ++counters_.stale;
    Log("event=discard kind=stale " + what + " (collecting iteration " + std::to_string(iteration_) + ")");
    return;
  }
  if (m.worker_id < 0 || m.worker_id >= config_.num_workers) {
    ++counters_.unknown_worker;
    Log("event=discard kind=unknown_worker " + what);
    return;
  }
  if (auto it = reports_.find(m.worker_id); it != reports_.end()) {
    ++counters_.duplicates;
    if (it->second.instance != m.worker_instance) {
      ++counters_.shared_ids;
      Log("event=warning kind=shared_worker_id " + what + ": processes " + it->second.instance + " and " +
          m.worker_instance + " both use this worker id; give each worker its own --worker-id");
    }
    return;
  }
  if (m.status != Batch::STATUS_OK) {
    failures_.push_back(m.error.empty() ? what + ": status " + std::to_string(m.status) : m.error);
    return;
  }
  const int steps = workers::StepsForWorker(config_.total_steps, config_.num_workers, m.worker_id);
  std::string error;
  auto batch = workers::BatchFromWire(m, steps, obs_dim_, act_dim_, &error);
  if (!batch) {
    ++counters_.invalid;
    last_invalid_ = what + ": " + error;
    Log("event=discard kind=invalid " + last_invalid_);
    return;
  }
  WorkerReport r;
  r.worker_id = m.worker_id;
  r.instance = m.worker_instance;
  r.steps = m.steps;
  r.collect_seconds = m.collect_us * 1e-6;
  r.score_seconds = m.score_us * 1e-6;
  r.env_steps_per_second = m.env_steps_per_second;
  r.reward_requests = m.reward_requests;
  r.client_sent = m.client_sent;
  r.client_resent = m.client_resent;
  r.client_deadline_exceeded = m.client_deadline_exceeded;
  reports_[m.worker_id] = r;
  received_[m.worker_id] = std::move(*batch);
  ++counters_.accepted;
}

Collection RolloutPool::Collect(const rl::Agent& agent, int64_t iteration) {
  EVB_THROW_UNLESS(iteration >= 1, "iterations count from 1, got " << iteration);
  const auto start = Clock::now();
  ByteWriter actor;
  agent.SaveActor(actor);
  actor_ = actor.bytes();
  obs_dim_ = agent.obs_dim();
  act_dim_ = agent.act_dim();
  iteration_ = iteration;
  received_.clear();
  reports_.clear();
  failures_.clear();
  last_invalid_.clear();

  // publish, then pump until every worker answered, re-requesting the missing ones
  Publish(0, {});
  auto interval =
      std::max(config_.rerequest_interval, std::chrono::duration_cast<std::chrono::milliseconds>(
                                               std::chrono::duration<double>(2.0 * last_seconds_)));
  const auto max_interval = 8 * interval;
  auto next_request = start + interval;
  const auto give_up = start + config_.deadline;
  int attempt = 0;
  for (;;) {
    // wait for batches (never past the next re-request or the deadline), then decide
    const auto wait = std::min(next_request, give_up) - Clock::now();
    pump_(std::clamp(std::chrono::duration_cast<std::chrono::milliseconds>(wait),
                     std::chrono::milliseconds(1), std::chrono::milliseconds(20)));
    if (!failures_.empty()) {
      std::string all;
      for (const auto& f : failures_) all += (all.empty() ? "" : "; ") + f;
      throw RolloutError("iteration " + std::to_string(iteration) + " failed: " + all);
    }
    if (static_cast<int>(received_.size()) == config_.num_workers) break;
    const auto now = Clock::now();
    std::vector<int32_t> missing;
    for (int k = 0; k < config_.num_workers; ++k)
      if (!received_.count(k)) missing.push_back(k);
    if (now >= give_up) {
      std::string ids;
      for (int32_t k : missing) ids += (ids.empty() ? "" : ", ") + std::to_string(k);
      std::string refused;
      if (const int64_t auth_rejected = counters().auth_rejected; auth_rejected > 0)
        refused = "; " + std::to_string(auth_rejected) + " batches so far were refused by authentication" +
                  (channels_->updates.keyed()
                       ? " (do the workers use the same --auth-key-file?)"
                       : " (the workers seal theirs: give the learner their --auth-key-file)");
      throw RolloutError("no batch from worker" + std::string(missing.size() > 1 ? "s " : " ") + ids +
                         " for iteration " + std::to_string(iteration) + " within " +
                         std::to_string(config_.deadline.count()) + " ms after " + std::to_string(attempt) +
                         " re-requests (are " + std::to_string(config_.num_workers) +
                         " rollout_worker processes running with worker ids 0-" +
                         std::to_string(config_.num_workers - 1) + " and the same --lcm-url?)" +
                         (last_invalid_.empty() ? "" : "; last invalid batch: " + last_invalid_) + refused);
    }
    if (now >= next_request) {
      Publish(++attempt, missing);
      Log("event=rerequest iteration=" + std::to_string(iteration) + " attempt=" + std::to_string(attempt) +
          " missing=" + std::to_string(missing.size()));
      interval = std::min(2 * interval, max_interval);
      next_request = now + interval;
    }
  }

  // joined in worker-id order
  Collection c;
  std::vector<rl::RolloutBatch> parts;
  for (auto& [k, b] : received_) parts.push_back(std::move(b));
  for (auto& [k, r] : reports_) c.reports.push_back(r);
  received_.clear();
  c.batch = rl::ConcatenateBatches(parts);
  c.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  c.rerequests = attempt;
  last_seconds_ = c.seconds;
  return c;
}

}  // namespace evb::learner

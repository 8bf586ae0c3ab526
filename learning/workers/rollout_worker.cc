#include "learning/workers/rollout_worker.h"

#include <algorithm>
#include <future>
#include <limits>

#include "core/base/check.h"
#include "core/base/serialize.h"
#include "learning/sim/locomotion.h"
#include "learning/workers/wire.h"
#include "protocol/channel.h"
#include "protocol/endpoints.h"

namespace evb::workers {

namespace {

using Batch = evblcm::rollout_batch;
using Clock = std::chrono::steady_clock;

int64_t NowMicros() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

int32_t MicrosSince(Clock::time_point start) {
  return static_cast<int32_t>(
      std::min<int64_t>(std::chrono::duration_cast<std::chrono::microseconds>(Clock::now() - start).count(),
                        std::numeric_limits<int32_t>::max()));
}

void StampStats(const client::RewardClient& rewards, Batch* b) {
  const client::ClientStats c = rewards.stats();
  b->client_sent = c.sent;
  b->client_resent = c.resent;
  b->client_deadline_exceeded = c.deadline_exceeded;
  b->client_stale_replies = c.stale_replies;
  b->worker_utime = NowMicros();
}

}  // namespace

RolloutWorker::RolloutWorker(std::shared_ptr<lcm::LCM> policy_lcm, std::shared_ptr<lcm::LCM> batch_lcm,
                             client::RewardClient& rewards, WorkerConfig config, std::ostream* log)
    : policy_lcm_(std::move(policy_lcm)),
      batch_lcm_(std::move(batch_lcm)),
      rewards_(rewards),
      config_(std::move(config)),
      log_(log),
      env_(sim::MakeEnvironment(config_.env)),
      collector_(*env_) {
  EVB_THROW_UNLESS(policy_lcm_ && batch_lcm_, "a rollout worker needs two LCM instances (or one twice)");
  EVB_THROW_UNLESS(config_.worker_id >= 0, "worker id must be >= 0, got " << config_.worker_id);
  EVB_THROW_UNLESS(!config_.model.empty(), "a rollout worker needs the reward model's name (--model)");
  EVB_THROW_UNLESS(config_.reward_chunk_rows >= 1,
                   "reward_chunk_rows must be positive, got " << config_.reward_chunk_rows);
  EVB_THROW_UNLESS(config_.env_attempts >= 1, "env_attempts must be positive, got " << config_.env_attempts);
  if (config_.instance_id.empty()) config_.instance_id = protocol::MakeClientId("worker");
  // with a key, only sealed updates are looked at and batches are sealed afresh at every publication
  channels_ = std::make_unique<RolloutChannels>(*policy_lcm_, config_.policy_channel, *batch_lcm_,
                                                config_.batch_channel, config_.auth_key, config_.auth_window);
  channels_->updates.Subscribe([this](evblcm::policy_update&& u) { OnUpdate(std::move(u)); },
                               [this](const protocol::Rejection& r) { OnRejected(r); });
}

RolloutWorker::~RolloutWorker() = default;

WorkerCounters RolloutWorker::counters() const {
  WorkerCounters c = counters_;
  const protocol::ChannelCounters ch = channels_->updates.counters();
  c.auth_rejected = ch.auth_rejected;
  c.decode_errors = ch.decode_errors + ch.handler_errors;  // a handler failure is an unusable update
  return c;
}

void RolloutWorker::Log(const std::string& line) {
  if (log_) *log_ << "rollout_worker " << config_.worker_id << ": " << line << std::endl;
}

void RolloutWorker::OnRejected(const protocol::Rejection& r) {
  if (r.kind == protocol::RejectKind::kAuth)
    Log("event=error kind=auth detail=" + r.detail);
  else
    Log(std::string("event=error kind=") + protocol::RejectKindName(r.kind) + " detail=\"" + r.detail + "\"");
}

void RolloutWorker::OnUpdate(evblcm::policy_update&& u) {
  // inside the update channel's guard: what throws here is counted and logged as a handler error
  ++counters_.updates;
  // only worker ids below num_workers, and on a re-request only the missing ones
  const bool listed = u.missing.empty() ||
                      std::find(u.missing.begin(), u.missing.end(), config_.worker_id) != u.missing.end();
  if (config_.worker_id >= u.num_workers || !listed) {
    ++counters_.not_for_me;
    return;
  }
  // the cached batch answers a re-publication of its iteration
  if (last_batch_ && last_batch_->learner_id == u.learner_id && last_batch_->iteration == u.iteration) {
    resend_requested_ = true;
    return;
  }
  // older than what was answered or queued for this learner: stale
  const bool same_learner_as_pending = pending_ && pending_->learner_id == u.learner_id;
  if ((u.learner_id == learner_id_ && u.iteration <= last_iteration_) ||
      (same_learner_as_pending && u.iteration <= pending_->iteration)) {
    ++counters_.stale;
    return;
  }
  pending_ = std::move(u);
}

bool RolloutWorker::Poll(std::chrono::milliseconds timeout) {
  // one wait, then whatever is queued, so the newest update wins
  if (policy_lcm_->handleTimeout(static_cast<int>(timeout.count())) > 0)
    while (policy_lcm_->handleTimeout(0) > 0) {
    }
  return RunPending();
}

bool RolloutWorker::RunPending() {
  bool published = false;
  // a resend is moot when the same learner has already moved on
  if (resend_requested_ && !(pending_ && last_batch_ && pending_->learner_id == last_batch_->learner_id)) {
    channels_->batches.PublishEncoded(last_bytes_);
    ++counters_.resends;
    Log("event=resend learner=" + last_batch_->learner_id +
        " iteration=" + std::to_string(last_batch_->iteration));
    published = true;
  }
  resend_requested_ = false;
  if (!pending_) return published;
  const evblcm::policy_update update = std::move(*pending_);
  pending_.reset();
  Batch b{};
  try {
    b = Work(update);
  } catch (const std::exception& e) {
    // a bug or an allocation failure: still an answer, never a dead worker
    b = Answer(update);
    b.status = Batch::STATUS_BAD_UPDATE;
    b.error = "worker " + std::to_string(config_.worker_id) + ": internal error: " + e.what();
    StampStats(rewards_, &b);
    Log("event=error kind=internal detail=\"" + b.error + "\"");
  }
  learner_id_ = update.learner_id;
  last_iteration_ = update.iteration;
  last_bytes_ = protocol::Encode(b);
  channels_->batches.PublishEncoded(last_bytes_);
  ++counters_.batches;
  if (b.status != Batch::STATUS_OK) ++counters_.failed;
  last_batch_ = std::move(b);
  return true;
}

void RolloutWorker::Serve(const std::function<bool()>& should_stop, std::chrono::milliseconds poll_interval) {
  while (!should_stop()) Poll(poll_interval);
}

evblcm::rollout_batch RolloutWorker::Answer(const evblcm::policy_update& u) const {
  Batch b{};  // value-initialised: lcm-gen leaves scalars undefined
  b.learner_id = u.learner_id;
  b.iteration = u.iteration;
  b.worker_id = config_.worker_id;
  b.worker_instance = config_.instance_id;
  b.status = Batch::STATUS_OK;
  return b;
}

evblcm::rollout_batch RolloutWorker::Work(const evblcm::policy_update& u) {
  const auto start = Clock::now();
  Batch b = Answer(u);
  const auto answer = [&](int8_t status, const std::string& why) {
    b.status = status;
    b.error = "worker " + std::to_string(config_.worker_id) + ": " + why;
    StampStats(rewards_, &b);
    Log("event=error kind=" + std::string(status == Batch::STATUS_REWARD_FAILED ? "reward" : "batch") +
        " learner=" + u.learner_id + " iteration=" + std::to_string(u.iteration) + " detail=\"" + b.error +
        "\"");
    return b;
  };

  // the update must fit this worker: environment, model, sizes, actor
  if (u.env != env_->name())
    return answer(Batch::STATUS_BAD_UPDATE,
                  "runs " + env_->name() + ", the learner asked for '" + u.env + "'");
  if (u.model != config_.model)
    return answer(Batch::STATUS_BAD_UPDATE,
                  "expects reward model '" + config_.model + "', the learner asked for '" + u.model + "'");
  if (u.total_steps < u.num_workers || u.total_steps / u.num_workers >= kMaxWorkerSteps ||
      u.reward_deadline_ms <= 0 || u.iteration < 1)
    return answer(Batch::STATUS_BAD_UPDATE, "bad update: iteration " + std::to_string(u.iteration) + ", " +
                                                std::to_string(u.total_steps) + " steps over " +
                                                std::to_string(u.num_workers) + " workers, reward deadline " +
                                                std::to_string(u.reward_deadline_ms) + " ms");
  rl::Agent agent;
  try {
    ByteReader in(u.actor.data(), u.actor.size());
    agent = rl::Agent::LoadActor(in);
    in.ExpectEnd();
  } catch (const std::exception& e) {
    return answer(Batch::STATUS_BAD_UPDATE, std::string("the actor does not load: ") + e.what());
  }
  if (agent.obs_dim() != env_->obs_dim() || agent.act_dim() != env_->act_dim() ||
      agent.normalizer.dim() != env_->obs_dim())
    return answer(Batch::STATUS_BAD_UPDATE,
                  "the actor takes " + std::to_string(agent.obs_dim()) + " observations and " +
                      std::to_string(agent.act_dim()) + " actions, " + env_->name() + " has " +
                      std::to_string(env_->obs_dim()) + " and " + std::to_string(env_->act_dim()));

  // a new learner starts a new episode
  if (u.learner_id != learner_id_) collector_.AbandonEpisode();
  const int steps = StepsForWorker(u.total_steps, u.num_workers, config_.worker_id);
  Rng rng(IterationSeed(static_cast<uint64_t>(u.seed), config_.worker_id, u.iteration, config_.seed));

  // collect; an environment error abandons the episode, so a retry starts a fresh one
  rl::RolloutBatch batch;
  std::string env_error;
  bool collected = false;
  for (int attempt = 0; attempt < config_.env_attempts && !collected; ++attempt) {
    try {
      batch = collector_.Collect(agent, steps, rng, u.deterministic != 0);
      collected = true;
    } catch (const std::exception& e) {
      env_error = e.what();
      Log("event=error kind=env attempt=" + std::to_string(attempt + 1) + " detail=\"" + env_error + "\"");
    }
  }
  if (!collected)
    return answer(Batch::STATUS_ENV_ERROR, "the environment failed " + std::to_string(config_.env_attempts) +
                                               " times; last: " + env_error);
  b.collect_us = MicrosSince(start);

  // the learned reward, only from reward_server: chunks in flight together
  const auto score_start = Clock::now();
  const std::chrono::milliseconds deadline(u.reward_deadline_ms);
  batch.reward.setConstant(std::numeric_limits<double>::quiet_NaN());  // never the true reward
  std::vector<std::future<client::ScoreResult>> parts;
  const Eigen::Index chunk = config_.reward_chunk_rows;
  for (Eigen::Index at = 0; at < batch.steps(); at += chunk) {
    const Eigen::Index m = std::min(chunk, batch.steps() - at);
    parts.push_back(
        rewards_.ScoreAsync(u.model, batch.obs.middleRows(at, m), batch.env_act.middleRows(at, m), deadline));
  }
  b.reward_requests = static_cast<int32_t>(parts.size());
  std::string reward_error;
  for (size_t k = 0; k < parts.size(); ++k) {
    client::ScoreResult r = parts[k].get();
    const Eigen::Index at = static_cast<Eigen::Index>(k) * chunk;
    if (!r.ok()) {
      if (reward_error.empty())
        reward_error = "reward_server did not score rows " + std::to_string(at) + "-" +
                       std::to_string(std::min(at + chunk, batch.steps())) + " with model '" + u.model +
                       "': " + client::ScoreStatusName(r.status) + ": " + r.error;
      continue;
    }
    batch.reward.segment(at, r.reward.size()) = r.reward;
  }
  b.score_us = MicrosSince(score_start);
  if (!reward_error.empty()) return answer(Batch::STATUS_REWARD_FAILED, reward_error);

  // the message
  BatchToWire(batch, &b);
  b.env_steps_per_second = b.collect_us > 0 ? static_cast<double>(steps) * 1e6 / b.collect_us : 0.0;
  StampStats(rewards_, &b);
  Log("event=batch learner=" + u.learner_id + " iteration=" + std::to_string(u.iteration) +
      " steps=" + std::to_string(steps) + " episodes=" + std::to_string(batch.episode_returns.size()) +
      " collect_ms=" + std::to_string(b.collect_us / 1000) +
      " score_ms=" + std::to_string(b.score_us / 1000) +
      " env_steps_per_s=" + std::to_string(static_cast<int64_t>(b.env_steps_per_second)));
  return b;
}

}  // namespace evb::workers

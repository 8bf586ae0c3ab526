#include "learning/rl/trainer.h"

#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <limits>
#include <numeric>
#include <ostream>
#include <sstream>

#include "core/base/check.h"
#include "core/io/npy.h"

namespace evb::rl {

namespace {

constexpr char kMagic[8] = {'E', 'V', 'B', 'R', 'L', 'C', 'K', 'P'};
constexpr uint32_t kFormatVersion = 1;

double Mean(const std::vector<double>& v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  return std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}

}  // namespace

UpdateBatch PrepareUpdate(const Agent& agent, const RolloutBatch& batch, double gamma, double lambda) {
  UpdateBatch ub;
  ub.z = agent.normalizer.Apply(batch.obs);
  ub.act = batch.act;
  ub.old_values = agent.value.Predict(ub.z);
  // V(s_{t+1}) at the truncated and batch-cut steps
  Vector bootstrap = Vector::Zero(batch.steps());
  if (!batch.final_steps.empty()) {
    const Vector final_values = agent.value.Predict(agent.normalizer.Apply(batch.final_obs));
    for (size_t k = 0; k < batch.final_steps.size(); ++k)
      bootstrap[batch.final_steps[k]] = final_values[static_cast<Eigen::Index>(k)];
  }
  GaeResult gae = ComputeGae(batch.reward, ub.old_values, bootstrap, batch.ends, gamma, lambda);
  ub.advantages = std::move(gae.advantages);
  ub.returns = std::move(gae.returns);
  ub.old_log_prob = agent.policy.LogProb(ub.z, ub.act);
  return ub;
}

const std::vector<std::string>& Trainer::CsvColumns() {
  static const std::vector<std::string> columns = {
      "iteration",         "total_steps",         "total_episodes",
      "episodes",          "mean_true_return",    "mean_episode_length",
      "mean_true_reward",  "mean_learned_reward", "kl",
      "entropy",           "value_loss",          "surrogate_gain",
      "line_search_steps", "clip_fraction",       "seconds",
      "steps_per_second"};
  return columns;
}

Trainer::Trainer(sim::Environment& env, Agent agent, std::unique_ptr<PolicyUpdater> updater, uint64_t seed,
                 TrainerOptions options)
    : env_(env),
      agent_(std::move(agent)),
      updater_(std::move(updater)),
      options_(std::move(options)),
      collector_(env),
      rng_(seed) {
  EVB_THROW_UNLESS(updater_ != nullptr, "the trainer needs a policy updater (TrpoUpdater or PpoUpdater)");
  EVB_THROW_UNLESS(agent_.obs_dim() == env.obs_dim() && agent_.act_dim() == env.act_dim() &&
                       agent_.normalizer.dim() == env.obs_dim() && agent_.value.obs_dim() == env.obs_dim(),
                   "the agent has " << agent_.obs_dim() << " inputs and " << agent_.act_dim()
                                    << " actions but " << env.name() << " has " << env.obs_dim() << " and "
                                    << env.act_dim());
  EVB_THROW_UNLESS(options_.checkpoint_every >= 0,
                   "checkpoint_every must be >= 0, got " << options_.checkpoint_every);
}

IterationStats Trainer::RunIteration() {
  const auto start = std::chrono::steady_clock::now();
  RolloutBatch batch = collector_.Collect(agent_, updater_->rollout_settings().steps_per_batch, rng_);
  return LearnFromBatch(std::move(batch),
                        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
}

IterationStats Trainer::LearnFromBatch(RolloutBatch batch, double collect_seconds) {
  const auto start = std::chrono::steady_clock::now();
  const RolloutSettings settings = updater_->rollout_settings();
  const Eigen::Index n = batch.steps();
  EVB_THROW_UNLESS(
      n > 0 && batch.obs.cols() == env_.obs_dim() && batch.act.rows() == n &&
          batch.act.cols() == env_.act_dim() && batch.env_act.rows() == n && batch.true_reward.size() == n &&
          batch.reward.size() == n && static_cast<Eigen::Index>(batch.ends.size()) == n &&
          batch.final_obs.rows() == static_cast<Eigen::Index>(batch.final_steps.size()),
      "the rollout batch's parts disagree with each other or with " << env_.name() << "'s dimensions");

  // the learner's reward from the source when one is plugged in
  if (reward_source_ != nullptr) reward_source_->Rewards(batch.obs, batch.env_act, &batch.reward);

  // values, bootstrap values, GAE, old log-probabilities
  const UpdateBatch ub = PrepareUpdate(agent_, batch, settings.gamma, settings.lambda);

  // policy and value update, then the normaliser sees the batch
  IterationStats s;
  s.update = updater_->Update(agent_, ub, rng_);
  agent_.normalizer.Update(batch.obs);

  // counters and statistics
  ++iteration_;
  total_steps_ += batch.steps();
  total_episodes_ += static_cast<int64_t>(batch.episode_returns.size());
  s.iteration = iteration_;
  s.total_steps = total_steps_;
  s.total_episodes = total_episodes_;
  s.episodes = static_cast<int>(batch.episode_returns.size());
  s.mean_true_return = Mean(batch.episode_returns);
  s.mean_episode_length =
      Mean(std::vector<double>(batch.episode_lengths.begin(), batch.episode_lengths.end()));
  s.mean_true_reward = batch.true_reward.mean();
  s.mean_learned_reward = batch.reward.mean();
  s.seconds =
      collect_seconds + std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  s.steps_per_second = s.seconds > 0 ? static_cast<double>(batch.steps()) / s.seconds : 0.0;

  // one csv row per iteration
  if (!options_.csv_path.empty()) {
    if (!csv_) csv_ = std::make_unique<CsvLog>(options_.csv_path, CsvColumns());
    csv_->Append({std::to_string(s.iteration), std::to_string(s.total_steps),
                  std::to_string(s.total_episodes), std::to_string(s.episodes), CsvNumber(s.mean_true_return),
                  CsvNumber(s.mean_episode_length), CsvNumber(s.mean_true_reward),
                  CsvNumber(s.mean_learned_reward), CsvNumber(s.update.kl), CsvNumber(s.update.entropy),
                  CsvNumber(s.update.value_loss), CsvNumber(s.update.surrogate_gain),
                  std::to_string(s.update.line_search_steps), CsvNumber(s.update.clip_fraction),
                  CsvNumber(s.seconds), CsvNumber(s.steps_per_second)});
  }
  return s;
}

void Trainer::Train(int64_t total_iterations, std::ostream* progress) {
  bool saved_last = true;
  while (iteration_ < total_iterations) {
    const IterationStats s = RunIteration();
    if (progress != nullptr) *progress << ProgressLine(s) << '\n' << std::flush;
    saved_last = false;
    if (!options_.checkpoint_path.empty() && options_.checkpoint_every > 0 &&
        iteration_ % options_.checkpoint_every == 0) {
      SaveCheckpoint(options_.checkpoint_path);
      saved_last = true;
    }
  }
  if (!options_.checkpoint_path.empty() && !saved_last) SaveCheckpoint(options_.checkpoint_path);
}

std::string Trainer::ProgressLine(const IterationStats& s) {
  std::ostringstream out;
  out << "iter " << s.iteration << "  steps " << s.total_steps << "  episodes " << s.total_episodes << " (+"
      << s.episodes << ")  return " << std::fixed << std::setprecision(2) << s.mean_true_return
      << "  learned r " << std::setprecision(4) << s.mean_learned_reward << "  kl " << std::setprecision(5)
      << s.update.kl << "  entropy " << std::setprecision(3) << s.update.entropy << "  vloss "
      << std::setprecision(4) << s.update.value_loss << "  steps/s " << std::setprecision(0)
      << s.steps_per_second;
  return out.str();
}

std::vector<uint8_t> Trainer::Serialize() const {
  ByteWriter payload;
  payload.PutString(updater_->name());
  agent_.Save(payload);
  ByteWriter state;
  updater_->Save(state);
  payload.PutBytes(state.bytes());
  payload.Put<int64_t>(iteration_);
  payload.Put<int64_t>(total_steps_);
  payload.Put<int64_t>(total_episodes_);
  payload.PutString(RngState(rng_));

  return FrameWithChecksum(kMagic, kFormatVersion, payload.bytes());
}

void Trainer::Deserialize(const std::vector<uint8_t>& bytes) {
  // frame checks before any parsing
  const FramePayload frame = ReadFrame(bytes, kMagic, "RL checkpoint", kFormatVersion);

  ByteReader in(frame.data, frame.size);
  const std::string kind = in.GetString();
  if (kind != updater_->name())
    throw FormatError("the checkpoint is of a '" + kind + "' run but this trainer uses '" + updater_->name() +
                      "'");
  Agent agent = Agent::Load(in);
  if (agent.obs_dim() != env_.obs_dim() || agent.act_dim() != env_.act_dim())
    throw FormatError("the checkpoint's agent has " + std::to_string(agent.obs_dim()) + " inputs and " +
                      std::to_string(agent.act_dim()) + " actions, " + env_.name() + " has " +
                      std::to_string(env_.obs_dim()) + " and " + std::to_string(env_.act_dim()));
  const std::vector<uint8_t> state = in.GetBytes();
  const auto iteration = in.Get<int64_t>();
  const auto total_steps = in.Get<int64_t>();
  const auto total_episodes = in.Get<int64_t>();
  Rng rng = RngFromState(in.GetString());
  in.ExpectEnd();
  if (iteration < 0 || total_steps < 0 || total_episodes < 0) throw FormatError("corrupt: negative counters");
  // the updater loads in place: restore its previous state if the record does not fit
  ByteWriter previous;
  updater_->Save(previous);
  try {
    ByteReader state_in(state);
    updater_->Load(state_in);
    state_in.ExpectEnd();
  } catch (...) {
    ByteReader restore(previous.bytes());
    updater_->Load(restore);
    throw;
  }
  agent_ = std::move(agent);
  iteration_ = iteration;
  total_steps_ = total_steps;
  total_episodes_ = total_episodes;
  rng_ = rng;
  collector_.AbandonEpisode();
}

void Trainer::SaveCheckpoint(const std::string& path) const {
  const std::vector<uint8_t> bytes = Serialize();
  WriteFileAtomically(path, std::string(bytes.begin(), bytes.end()));
}

void Trainer::LoadCheckpoint(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  EVB_THROW_UNLESS(in, "cannot open the checkpoint " << path);
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  try {
    Deserialize(bytes);
  } catch (const FormatError& e) {
    EVB_THROW_UNLESS(false, "checkpoint " << path << ": " << e.what());
  }
}

}  // namespace evb::rl

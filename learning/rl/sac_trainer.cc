#include "learning/rl/sac_trainer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iterator>
#include <limits>
#include <sstream>

#include "core/base/check.h"
#include "core/base/serialize.h"
#include "core/io/npy.h"

namespace evb::rl {

namespace {

constexpr char kMagic[8] = {'E', 'V', 'B', 'S', 'A', 'C', 'C', 'K'};
// 2: the demonstrations' own buffer (demo_share) after the counters
constexpr uint32_t kFormatVersion = 2;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

void Validate(const SacTrainerOptions& o) {
  EVB_THROW_UNLESS(o.replay_capacity >= 1, "replay capacity must be positive, got " << o.replay_capacity);
  EVB_THROW_UNLESS(o.random_steps >= 0 && o.update_after >= 1,
                   "random steps must be >= 0 and update-after >= 1, got " << o.random_steps << " and "
                                                                            << o.update_after);
  EVB_THROW_UNLESS(std::isfinite(o.updates_per_step) && o.updates_per_step > 0 && o.updates_per_step <= 64,
                   "updates per step must be in (0, 64], got " << o.updates_per_step);
  EVB_THROW_UNLESS(o.chunk_steps >= 1 && o.steps_per_iteration >= 1 && o.steps_per_iteration % o.chunk_steps == 0,
                   "steps per iteration (" << o.steps_per_iteration << ") must be a positive multiple of the chunk ("
                                           << o.chunk_steps << ")");
  EVB_THROW_UNLESS(o.log_reward_floor >= 0 && o.log_reward_floor < 1,
                   "the log-reward floor must be in [0, 1), got " << o.log_reward_floor);
  EVB_THROW_UNLESS(o.reward_cap > 0 && o.reward_cap <= 1, "the reward cap must be in (0, 1], got " << o.reward_cap);
  EVB_THROW_UNLESS(std::isfinite(o.smooth_reward_weight) && o.smooth_reward_weight >= 0,
                   "the smooth reward's weight must be >= 0, got " << o.smooth_reward_weight);
  EVB_THROW_UNLESS(o.smooth_reward_power > 0 && o.smooth_reward_power < 1,
                   "the smooth reward's power must be in (0, 1), got " << o.smooth_reward_power);
  EVB_THROW_UNLESS(o.demo_share >= 0 && o.demo_share < 1, "the demonstrations' minibatch share must be in [0, 1), got "
                                                             << o.demo_share);
  EVB_THROW_UNLESS(o.eval_every >= 0 && o.eval_episodes >= 1,
                   "eval-every must be >= 0 and eval episodes >= 1, got " << o.eval_every << " and "
                                                                          << o.eval_episodes);
}

FloatRows ToRow(const Eigen::VectorXd& v) { return v.cast<float>().transpose(); }

// with a log reward the absorbing state's reward is the floor's
SacOptions WithAbsorbingReward(const SacTrainerOptions& o) {
  SacOptions s = o.sac;
  if (o.log_reward_floor > 0) s.absorbing_reward = static_cast<float>(std::log(o.log_reward_floor));
  return s;
}

}  // namespace

SacTrainer::SacTrainer(sim::Environment& env, sim::Environment& eval_env, RewardSource* rewards,
                       const SacTrainerOptions& options, uint64_t seed)
    : env_(env),
      eval_env_(eval_env),
      rewards_(rewards),
      options_(options),
      sac_(env.obs_dim(), env.act_dim(), WithAbsorbingReward(options), seed),
      buffer_(options.replay_capacity, env.obs_dim(), env.act_dim()),
      rng_(seed + 7),
      low_(env.action_low()),
      high_(env.action_high()) {
  Validate(options_);
  EVB_THROW_UNLESS(eval_env.obs_dim() == env.obs_dim() && eval_env.act_dim() == env.act_dim(),
                   "the evaluation environment's widths differ from the training environment's");
  EVB_THROW_UNLESS((high_.array() > low_.array()).all() && low_.allFinite() && high_.allFinite(),
                   env.name() << " needs finite action bounds with low < high for a squashed policy");
}

SacTrainer::~SacTrainer() = default;

Eigen::VectorXd SacTrainer::ToEnvAction(const FloatRows& a) const {
  // (-1, 1) onto [low, high]
  const Eigen::VectorXd u = a.row(0).transpose().cast<double>();
  return low_.array() + 0.5 * (u.array() + 1.0) * (high_ - low_).array();
}

int64_t SacTrainer::AddDemonstrations(const RowMatrix& obs, const RowMatrix& act, int traj_len) {
  EVB_THROW_UNLESS(rewards_ != nullptr, "demonstration replay needs a learned reward (the demonstrations' true reward is unknown)");
  EVB_THROW_UNLESS(total_steps_ == 0 && buffer_.size() == 0 && demos_.size() == 0,
                   "demonstrations go into a fresh replay buffer only");
  EVB_THROW_UNLESS(obs.rows() == act.rows() && obs.cols() == env_.obs_dim() && act.cols() == env_.act_dim(),
                   "demonstrations of " << obs.rows() << " x " << obs.cols() << " observations and " << act.rows()
                                        << " x " << act.cols() << " actions do not fit this environment ("
                                        << env_.obs_dim() << ", " << env_.act_dim() << ")");
  EVB_THROW_UNLESS(traj_len >= 2 && obs.rows() % traj_len == 0,
                   "--demo-traj-len " << traj_len << " must be >= 2 and divide the " << obs.rows() << " rows");
  Vector reward;
  rewards_->Rewards(obs, act, &reward);
  EVB_THROW_UNLESS(reward.size() == obs.rows() && reward.allFinite(),
                   rewards_->name() << " gave no finite reward for every demonstration row");
  ToLearnerReward(&reward);
  const int act_dim = env_.act_dim();
  const bool apart = options_.demo_share > 0;
  if (apart) demos_ = ReplayBuffer(obs.rows(), env_.obs_dim(), act_dim);
  ReplayBuffer& into = apart ? demos_ : buffer_;
  int64_t added = 0;
  for (Eigen::Index i = 0; i < obs.rows(); ++i) {
    if ((i + 1) % traj_len == 0) continue;  // a trajectory's last row: no successor
    FloatRows a(1, act_dim);
    for (int j = 0; j < act_dim; ++j) {
      const double u = 2.0 * (act(i, j) - low_[j]) / (high_[j] - low_[j]) - 1.0;  // onto (-1, 1)
      a(0, j) = static_cast<float>(std::clamp(u, -1.0, 1.0));
    }
    into.Add(obs.row(i).cast<float>(), a, static_cast<float>(reward[i]), obs.row(i + 1).cast<float>(), false);
    ++added;
  }
  return added;
}

void SacTrainer::ToLearnerReward(Vector* reward) const {
  if (options_.smooth_reward_weight > 0) {
    const double w = options_.smooth_reward_weight;
    // r^k of a support reward in [0, 1]; a negative r (not a support reward) would have no real power
    EVB_THROW_UNLESS((reward->array() >= 0).all(), "a smooth reward needs rewards >= 0 (support rewards)");
    *reward =
        ((reward->array() + w * reward->array().pow(options_.smooth_reward_power)) / (1.0 + w)).matrix();
  }
  if (options_.reward_cap < 1) *reward = reward->array().min(options_.reward_cap).matrix() / options_.reward_cap;
  if (options_.log_reward_floor > 0) *reward = reward->array().max(options_.log_reward_floor).log().matrix();
}

SacUpdateStats SacTrainer::Update() {
  if (demos_.size() == 0) return sac_.Update(buffer_, rng_);
  const int n = sac_.options().batch_size;
  const int from_demos = std::clamp(static_cast<int>(std::lround(options_.demo_share * n)), 0, n);
  SampleMixed(demos_, from_demos, buffer_, n, rng_, &batch_);
  return sac_.Update(batch_, rng_);
}

SacIterationStats SacTrainer::RunIteration() {
  const auto start = Clock::now();
  if (!options_.csv_path.empty() && !csv_) csv_ = std::make_unique<CsvLog>(options_.csv_path, CsvColumns());
  SacIterationStats s;
  double returns = 0, lengths = 0, true_reward = 0, learned_reward = 0;
  const int obs_dim = env_.obs_dim(), act_dim = env_.act_dim();
  const int chunk = options_.chunk_steps;
  FloatRows c_obs(chunk, obs_dim), c_next(chunk, obs_dim), c_act(chunk, act_dim);
  RowMatrix r_obs(chunk, obs_dim), r_act(chunk, act_dim);
  std::vector<uint8_t> c_terminal(chunk);
  Vector c_true(chunk), c_reward;
  int64_t updates = 0;
  for (int done = 0; done < options_.steps_per_iteration; done += chunk) {
    // a chunk of environment steps with the current actor
    for (int t = 0; t < chunk; ++t) {
      if (!in_episode_) {
        obs_ = env_.Reset(rng_());
        in_episode_ = true;
        episode_return_ = 0;
        episode_length_ = 0;
      }
      const FloatRows o = ToRow(obs_);
      FloatRows a(1, act_dim);
      if (total_steps_ < options_.random_steps) {
        for (int j = 0; j < act_dim; ++j) a(0, j) = static_cast<float>(2.0 * Uniform01(rng_) - 1.0);
      } else {
        a = sac_.Act(o, rng_);
      }
      const Eigen::VectorXd env_act = ToEnvAction(a);
      sim::StepResult r = env_.Step(env_act);
      c_obs.row(t) = o;
      c_act.row(t) = a;
      c_next.row(t) = ToRow(r.observation);
      c_terminal[t] = r.terminated ? 1 : 0;
      r_obs.row(t) = obs_.transpose();
      r_act.row(t) = env_act.transpose();
      c_true[t] = r.reward;
      ++total_steps_;
      episode_return_ += r.reward;
      ++episode_length_;
      if (r.terminated || r.truncated) {
        in_episode_ = false;
        ++s.episodes;
        ++total_episodes_;
        returns += episode_return_;
        lengths += episode_length_;
      } else {
        obs_ = std::move(r.observation);
      }
    }
    // the chunk's rewards, scored once as the transitions enter the buffer
    const auto reward_start = Clock::now();
    if (rewards_ != nullptr) {
      rewards_->Rewards(r_obs, r_act, &c_reward);
      EVB_THROW_UNLESS(c_reward.size() == chunk && c_reward.allFinite(),
                       rewards_->name() << " gave " << c_reward.size() << " rewards (or a non-finite one) for "
                                        << chunk << " rows");
    } else {
      c_reward = c_true;
    }
    s.reward_seconds += Since(reward_start);
    learned_reward += c_reward.sum();  // the source's reward, whatever the learner makes of it
    ToLearnerReward(&c_reward);
    for (int t = 0; t < chunk; ++t)
      buffer_.Add(c_obs.row(t), c_act.row(t), static_cast<float>(c_reward[t]), c_next.row(t), c_terminal[t] != 0);
    true_reward += c_true.sum();
    // gradient updates at the update-to-data ratio
    const auto update_start = Clock::now();
    if (buffer_.size() >= options_.update_after) {
      update_debt_ += chunk * options_.updates_per_step;
      while (update_debt_ >= 1.0) {
        s.update = Update();
        update_debt_ -= 1.0;
        ++updates;
      }
    }
    s.update_seconds += Since(update_start);
  }
  ++iteration_;
  s.iteration = iteration_;
  s.total_steps = total_steps_;
  s.total_episodes = total_episodes_;
  s.updates = sac_.updates();
  s.mean_true_return = s.episodes > 0 ? returns / s.episodes : kNaN;
  s.mean_episode_length = s.episodes > 0 ? lengths / s.episodes : kNaN;
  s.mean_true_reward = true_reward / options_.steps_per_iteration;
  s.mean_learned_reward = learned_reward / options_.steps_per_iteration;
  s.eval_return = kNaN;
  if (options_.eval_every > 0 && iteration_ % options_.eval_every == 0) {
    double sd = 0;
    MeanStd(Evaluate(options_.eval_episodes, options_.eval_seed), &s.eval_return, &sd);
  }
  s.seconds = Since(start);
  s.steps_per_second = options_.steps_per_iteration / std::max(1e-9, s.seconds);
  s.updates_per_second = updates / std::max(1e-9, s.update_seconds);
  if (csv_)
    csv_->Append({std::to_string(s.iteration), std::to_string(s.total_steps), std::to_string(s.total_episodes),
                  std::to_string(s.episodes), CsvNumber(s.mean_true_return), CsvNumber(s.mean_episode_length),
                  CsvNumber(s.mean_true_reward), CsvNumber(s.mean_learned_reward), CsvNumber(s.eval_return),
                  std::to_string(s.updates), CsvNumber(s.update.critic_loss), CsvNumber(s.update.actor_loss),
                  CsvNumber(s.update.alpha), CsvNumber(s.update.entropy), CsvNumber(s.update.q_mean),
                  CsvNumber(s.seconds), CsvNumber(s.steps_per_second), CsvNumber(s.updates_per_second)});
  return s;
}

std::vector<double> SacTrainer::Evaluate(int episodes, uint64_t seed) {
  EVB_THROW_UNLESS(episodes >= 1, "evaluation needs at least one episode, got " << episodes);
  std::vector<double> out;
  for (int e = 0; e < episodes; ++e) {
    // one full episode of the deterministic action tanh(mu(s))
    Eigen::VectorXd obs = eval_env_.Reset(seed + static_cast<uint64_t>(e));
    double total = 0;
    for (int t = 0; t <= eval_env_.max_episode_steps(); ++t) {
      const sim::StepResult r = eval_env_.Step(ToEnvAction(sac_.MeanAction(ToRow(obs))));
      total += r.reward;
      if (r.terminated || r.truncated) break;
      obs = r.observation;
    }
    out.push_back(total);
  }
  return out;
}

const std::vector<std::string>& SacTrainer::CsvColumns() {
  // the first eight as the on-policy log's, so TailReturn and the report read both
  static const std::vector<std::string> columns = {
      "iteration",   "total_steps",  "total_episodes",     "episodes",         "mean_true_return",
      "mean_episode_length", "mean_true_reward", "mean_learned_reward", "eval_return", "updates",
      "critic_loss", "actor_loss",   "alpha",              "entropy",          "q_mean",
      "seconds",     "steps_per_second", "updates_per_second"};
  return columns;
}

std::string SacTrainer::ProgressLine(const SacIterationStats& s) {
  std::ostringstream out;
  out << "iter " << s.iteration << "  steps " << s.total_steps << "  episodes " << s.total_episodes << " (+"
      << s.episodes << ")  return " << std::fixed << std::setprecision(1) << s.mean_true_return;
  if (!std::isnan(s.eval_return)) out << "  eval " << s.eval_return;
  out << "  learned r " << std::setprecision(4) << s.mean_learned_reward << "  q " << std::setprecision(2)
      << s.update.q_mean << "  closs " << std::setprecision(4) << s.update.critic_loss << "  alpha "
      << s.update.alpha << "  entropy " << std::setprecision(2) << s.update.entropy << "  steps/s "
      << std::setprecision(0) << s.steps_per_second << "  updates/s " << s.updates_per_second;
  return out.str();
}

void SacTrainer::SaveCheckpoint(const std::string& path) const {
  ByteWriter payload;
  sac_.Save(payload);
  buffer_.Save(payload);
  payload.PutString(RngState(rng_));
  payload.Put<int64_t>(iteration_);
  payload.Put<int64_t>(total_steps_);
  payload.Put<int64_t>(total_episodes_);
  payload.Put<double>(update_debt_);
  payload.Put<uint8_t>(demos_.size() > 0 ? 1 : 0);
  if (demos_.size() > 0) demos_.Save(payload);
  const std::vector<uint8_t> bytes = FrameWithChecksum(kMagic, kFormatVersion, payload.bytes());
  WriteFileAtomically(path, std::string(bytes.begin(), bytes.end()));
}

void SacTrainer::LoadCheckpoint(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  EVB_THROW_UNLESS(in, "cannot open the checkpoint " << path);
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  try {
    // the frame's reader checks the version too (core/base/serialize.h)
    const FramePayload frame = ReadFrame(bytes, kMagic, "SAC checkpoint", kFormatVersion,
                                         "; start the run again with this build (its progress is in the log)");
    ByteReader r(frame.data, frame.size);
    Sac sac = Sac::Load(r);
    ReplayBuffer buffer = ReplayBuffer::Load(r);
    Rng rng = RngFromState(r.GetString());
    const int64_t iteration = r.Get<int64_t>(), steps = r.Get<int64_t>(), episodes = r.Get<int64_t>();
    const double debt = r.Get<double>();
    ReplayBuffer demos;
    if (r.Get<uint8_t>() != 0) demos = ReplayBuffer::Load(r);
    r.ExpectEnd();
    if (sac.obs_dim() != env_.obs_dim() || sac.act_dim() != env_.act_dim() ||
        buffer.obs_dim() != env_.obs_dim() || buffer.act_dim() != env_.act_dim() ||
        (demos.size() > 0 && (demos.obs_dim() != env_.obs_dim() || demos.act_dim() != env_.act_dim())))
      throw FormatError("widths do not match " + env_.name());
    sac_ = std::move(sac);
    buffer_ = std::move(buffer);
    demos_ = std::move(demos);
    rng_ = rng;
    iteration_ = iteration;
    total_steps_ = steps;
    total_episodes_ = episodes;
    update_debt_ = debt;
    in_episode_ = false;
  } catch (const FormatError& e) {
    EVB_THROW_UNLESS(false, "checkpoint " << path << ": " << e.what());
  }
}

}  // namespace evb::rl

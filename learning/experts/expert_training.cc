#include "learning/experts/expert_training.h"

#include <chrono>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <ostream>
#include <sstream>
#include <stdexcept>

#include "core/base/check.h"
#include "learning/experts/actor_file.h"
#include "learning/experts/demos.h"
#include "core/io/npy.h"
#include "learning/rl/learner_factory.h"
#include "learning/rl/rollout.h"
#include "learning/rl/trainer.h"
#include "learning/sim/locomotion.h"
#include "tools/cli/json.h"

namespace evb::experts {

namespace {

constexpr int kCollectRetries = 3;                 // environment errors tolerated per iteration
constexpr uint64_t kEvalSeedOffset = 1'000'000;    // evaluation resets never reuse training seeds
constexpr uint64_t kSelectSeedOffset = 2'000'000;  // nor do the selection evaluations reuse either
constexpr uint64_t kSeedMix = 0x9E3779B97F4A7C15;  // golden-ratio increment (splitmix64)

// splitmix64 finaliser: independent collection streams per (seed, iteration)
uint64_t MixSeed(uint64_t seed, uint64_t iteration) {
  uint64_t z = seed + kSeedMix * (iteration + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EB;
  return z ^ (z >> 31);
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// cuts the log back to the checkpoint's iteration (a resumed run redoes the iterations after it)
void TrimLog(const std::string& path, int64_t iteration, std::ostream* progress) {
  const size_t dropped = rl::TrimCsvLog(path, iteration);
  if (dropped > 0 && progress != nullptr)
    *progress << "cut " << dropped << " log rows after iteration " << iteration
              << " (not in the checkpoint)\n";
}

// sum of the log's per-iteration seconds
double LoggedSeconds(const std::string& path) {
  const rl::CsvTable log = rl::ReadCsvTable(path);
  double total = 0.0;
  if (log.header.empty()) return total;
  for (double s : log.Numbers("seconds")) total += s;
  return total;
}

// PPO's networks (widths and initial log std from the settings) for either update rule; TRPO
// with gamma 0.99 and lambda 0.98, PPO annealed over the budget without the value clip
rl::LearnerSettings LearnerSettingsFor(const ExpertSettings& s) {
  rl::LearnerSettings l = rl::DefaultLearnerSettings(s.algo);
  l.policy = rl::PpoPolicyOptions();
  l.value = rl::PpoValueOptions();
  l.policy.hidden = s.hidden;
  l.policy.init_log_std = s.init_log_std;
  l.value.hidden = s.hidden;
  l.trpo.steps_per_batch = s.batch;
  l.trpo.gamma = 0.99;
  l.trpo.lambda = 0.98;
  l.ppo.steps_per_batch = s.batch;
  l.ppo.learning_rate = s.learning_rate;
  l.ppo.anneal_updates = s.anneal ? static_cast<int>(s.iterations()) : 0;
  // the value targets are scaled returns of tens: the clip of 0.2 per update would stall the fit
  l.ppo.clip_value_loss = false;
  l.ppo.target_kl = s.target_kl;
  return l;
}

cli::Json ReturnsJson(const ReturnSummary& rs) {
  cli::Json j;
  j["mean"] = rs.mean;
  j["std"] = rs.std;
  j["returns"] = rs.returns;
  j["lengths"] = std::vector<double>(rs.lengths.begin(), rs.lengths.end());
  return j;
}

std::string ResultJson(const ExpertSettings& s, const ExpertResult& r) {
  cli::Json json;
  json["env"] = s.env;
  json["algo"] = s.algo;
  json["seed"] = s.seed;
  json["budget_steps"] = s.steps;
  json["batch"] = s.batch;
  json["hidden"] = std::vector<double>(s.hidden.begin(), s.hidden.end());
  json["learning_rate"] = s.learning_rate;
  json["anneal"] = s.anneal;
  json["reward_scale"] = s.reward_scale;
  json["init_log_std"] = s.init_log_std;
  json["target_kl"] = s.target_kl;
  json["iterations"] = r.iterations;
  json["steps"] = r.steps;
  json["episodes"] = r.episodes;
  json["train_seconds"] = r.train_seconds;
  json["steps_per_second"] = r.steps_per_second;
  json["eval_episodes"] = s.eval_episodes;
  json["eval_seed"] = s.seed + kEvalSeedOffset;
  json["deterministic"] = ReturnsJson(r.deterministic);
  json["stochastic"] = ReturnsJson(r.stochastic);
  if (s.select_every > 0) {
    cli::Json sel;
    sel["every"] = s.select_every;
    sel["episodes"] = s.select_episodes;
    sel["seed"] = s.seed + kSelectSeedOffset;
    sel["chosen"] = r.selected;
    sel["iteration"] = r.selected_iteration;
    sel["selection_mean"] = r.selection_mean;
    json["selection"] = sel;
    if (r.selected) {
      cli::Json last;
      last["iteration"] = r.iterations;
      last["deterministic"] = ReturnsJson(r.last_deterministic);
      last["stochastic"] = ReturnsJson(r.last_stochastic);
      json["last"] = last;
    }
  }
  return cli::JsonLine(json) + "\n";
}

// The selection record of a run directory: selection.csv's rows (cut back to the checkpoint on
// resume) and the best of them, whose policy is best.actor.
class Selection {
 public:
  Selection(const ExpertSettings& s, const RunFiles& files, int64_t checkpoint_iteration)
      : settings_(s), files_(files) {
    rl::TrimCsvLog(files.selection_csv, checkpoint_iteration);
    const rl::CsvTable table = rl::ReadCsvTable(files.selection_csv);
    if (!table.header.empty()) {
      const std::vector<double> iterations = table.Numbers("iteration");
      const std::vector<double> means = table.Numbers("mean");
      for (size_t i = 0; i < means.size(); ++i) {
        last_iteration_ = static_cast<int64_t>(iterations[i]);
        if (means[i] > best_mean_) best_mean_ = means[i], best_iteration_ = last_iteration_;
      }
    }
    // with no row on record any best.actor is left from a kill before its row: the next evaluation redoes it
    if (best_iteration_ < 0) std::filesystem::remove(files.best_actor);
  }

  // true when the trainer stands at a selection iteration not yet evaluated (also right after a
  // resume that was killed between the checkpoint and the evaluation)
  bool Due(int64_t iteration) const {
    return settings_.select_every > 0 && iteration > 0 && iteration % settings_.select_every == 0 &&
           iteration > last_iteration_;
  }

  // evaluates the mean action on the selection seeds; a new best is written (actor, then its JSON)
  // before the row, so a kill in between only makes the resumed run evaluate this iteration again
  void Evaluate(const rl::Trainer& trainer, std::ostream* progress) {
    Rng unused(0);  // mean actions draw nothing
    const ReturnSummary r = EvaluatePolicy(settings_.env, trainer.agent(), settings_.select_episodes,
                                           settings_.seed + kSelectSeedOffset, true, unused);
    const int64_t iteration = trainer.iteration();
    if (r.mean > best_mean_) {
      best_mean_ = r.mean;
      best_iteration_ = iteration;
      SaveActorFile(files_.best_actor, trainer.agent());
      cli::Json j;
      j["iteration"] = iteration;
      j["steps"] = trainer.total_steps();
      j["selection"] = ReturnsJson(r);
      WriteFileAtomically(files_.best_json, cli::JsonLine(j) + "\n");
    }
    rl::CsvLog log(files_.selection_csv,
                   {"iteration", "steps", "mean", "std", "best_iteration", "best_mean"});
    log.Append({std::to_string(iteration), std::to_string(trainer.total_steps()), rl::CsvNumber(r.mean),
                rl::CsvNumber(r.std), std::to_string(best_iteration_), rl::CsvNumber(best_mean_)});
    last_iteration_ = iteration;
    if (progress != nullptr)
      *progress << "selection at iteration " << iteration << ": mean action " << r.mean << " +- " << r.std
                << " over " << settings_.select_episodes << " episodes (best " << best_mean_
                << " at iteration " << best_iteration_ << ")\n";
  }

  bool has_best() const { return best_iteration_ >= 0; }
  int64_t best_iteration() const { return best_iteration_; }
  double best_mean() const { return best_mean_; }

 private:
  const ExpertSettings& settings_;
  const RunFiles& files_;
  int64_t last_iteration_ = 0;
  int64_t best_iteration_ = -1;
  double best_mean_ = -std::numeric_limits<double>::infinity();
};

}  // namespace

RunFiles::RunFiles(const std::string& d)
    : dir(d),
      settings(d + "/settings.txt"),
      checkpoint(d + "/checkpoint"),
      csv(d + "/progress.csv"),
      actor(d + "/expert.actor"),
      final_json(d + "/final.json"),
      selection_csv(d + "/selection.csv"),
      best_actor(d + "/best.actor"),
      best_json(d + "/best.json"),
      last_actor(d + "/last.actor") {}

std::string ExpertSettings::Describe() const {
  std::ostringstream s;
  s << "env " << env << "\nalgo " << algo << "\nseed " << seed << "\nhidden";
  for (int h : hidden) s << ' ' << h;
  s << "\nbatch " << batch << "\nlearning_rate " << learning_rate << "\nanneal " << (anneal ? 1 : 0)
    << "\nreward_scale " << reward_scale << "\n";
  // written only when set, so directories started before the option existed still match
  if (init_log_std != 0.0) s << "init_log_std " << init_log_std << "\n";
  if (target_kl != 0.0) s << "target_kl " << target_kl << "\n";
  // selection changes what becomes the expert, so a directory keeps it
  if (select_every > 0)
    s << "select_every " << select_every << "\nselect_episodes " << select_episodes << "\n";
  return s.str();
}

void ExpertSettings::Validate() const {
  sim::MakeEnvironment(env);  // throws for unknown names, listing the valid ones
  EVB_THROW_UNLESS(algo == "ppo" || algo == "trpo", "--algo must be ppo or trpo, got '" << algo << "'");
  EVB_THROW_UNLESS(steps >= 1, "--steps must be at least 1, got " << steps);
  EVB_THROW_UNLESS(batch >= 2, "--batch must be at least 2, got " << batch);
  EVB_THROW_UNLESS(!hidden.empty(), "--hidden needs at least one layer width, e.g. 64,64");
  for (int h : hidden) EVB_THROW_UNLESS(h >= 1, "--hidden widths must be >= 1, got " << h);
  EVB_THROW_UNLESS(learning_rate > 0, "--lr must be > 0, got " << learning_rate);
  EVB_THROW_UNLESS(target_kl >= 0, "--target-kl must be >= 0 (0: off), got " << target_kl);
  EVB_THROW_UNLESS(algo == "ppo" || target_kl == 0, "--target-kl applies to PPO only");
  EVB_THROW_UNLESS(reward_scale > 0, "--reward-scale must be > 0, got " << reward_scale);
  EVB_THROW_UNLESS(checkpoint_every >= 1, "--checkpoint-every must be >= 1, got " << checkpoint_every);
  EVB_THROW_UNLESS(eval_episodes >= 1, "--eval-episodes must be >= 1, got " << eval_episodes);
  EVB_THROW_UNLESS(select_every >= 0, "--select-every must be >= 0 (0: off), got " << select_every);
  EVB_THROW_UNLESS(select_episodes >= 1, "--select-episodes must be >= 1, got " << select_episodes);
}

ReturnSummary EvaluatePolicy(const std::string& env_name, const rl::Agent& agent, int episodes, uint64_t seed,
                             bool deterministic, Rng& rng) {
  const std::unique_ptr<sim::Environment> env = sim::MakeEnvironment(env_name);
  ReturnSummary r;
  for (int e = 0; e < episodes; ++e) {
    const Episode ep = RunEpisode(*env, agent, seed + static_cast<uint64_t>(e), deterministic, rng);
    r.returns.push_back(ep.true_return);
    r.lengths.push_back(ep.length);
  }
  rl::MeanStd(r.returns, &r.mean, &r.std);
  return r;
}

ExpertResult TrainExpert(const ExpertSettings& settings, const std::string& dir, std::ostream* progress) {
  settings.Validate();
  const RunFiles files(dir);
  std::filesystem::create_directories(dir);

  // a directory belongs to one set of settings (the budget may grow)
  const std::string described = settings.Describe();
  if (std::filesystem::exists(files.settings)) {
    const std::string stored = ReadText(files.settings);
    EVB_THROW_UNLESS(stored == described,
                     dir << " holds a run with other settings:\n"
                         << stored << "this call asks for:\n"
                         << described << "repeat the original options, or pass a new --out directory");
  } else {
    WriteFileAtomically(files.settings, described);
  }

  // agent, updater and trainer; the checkpoint when there is one
  const std::unique_ptr<sim::Environment> env = sim::MakeEnvironment(settings.env);
  rl::Learner learner = rl::MakeLearner(LearnerSettingsFor(settings), env->obs_dim(), env->act_dim(), settings.seed);
  rl::TrainerOptions trainer_options;
  trainer_options.csv_path = files.csv;
  rl::Trainer trainer(*env, std::move(learner.agent), std::move(learner.updater), settings.seed + 2,
                      trainer_options);
  ExpertResult result;
  if (std::filesystem::exists(files.checkpoint)) {
    trainer.LoadCheckpoint(files.checkpoint);
    result.resumed = true;
    if (progress != nullptr)
      *progress << "resuming " << dir << " at iteration " << trainer.iteration() << " ("
                << trainer.total_steps() << " steps)\n";
  }
  TrimLog(files.csv, trainer.iteration(), progress);
  const int64_t total_iterations = settings.iterations();
  if (trainer.iteration() >= total_iterations && std::filesystem::exists(files.final_json) &&
      std::filesystem::exists(files.actor)) {
    result.already_done = true;
    result.iterations = trainer.iteration();
    result.steps = trainer.total_steps();
    result.episodes = trainer.total_episodes();
    if (progress != nullptr) *progress << dir << " is finished (" << files.final_json << "); nothing to do\n";
    return result;
  }

  // the loop: collect on a stream fixed by (seed, iteration), scale the reward, update, checkpoint
  rl::RolloutCollector collector(*env);
  const double scale = settings.reward_scale;
  Selection selection(settings, files, trainer.iteration());
  if (selection.Due(trainer.iteration())) selection.Evaluate(trainer, progress);
  while (trainer.iteration() < total_iterations) {
    Rng rng(MixSeed(settings.seed, static_cast<uint64_t>(trainer.iteration())));
    const auto start = std::chrono::steady_clock::now();
    rl::RolloutBatch batch;
    for (int attempt = 0;; ++attempt) {
      try {
        batch = collector.Collect(trainer.agent(), settings.batch, rng);
        break;
      } catch (const std::runtime_error& e) {
        // a MuJoCo warning ends the episode; the collector resets on the next call
        if (attempt + 1 >= kCollectRetries || dynamic_cast<const InputError*>(&e) != nullptr) throw;
        if (progress != nullptr)
          *progress << "environment error, batch collected again: " << e.what() << "\n";
      }
    }
    batch.reward = batch.true_reward * scale;
    const double collect_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const rl::IterationStats s = trainer.LearnFromBatch(std::move(batch), collect_seconds);
    if (progress != nullptr) *progress << rl::Trainer::ProgressLine(s) << '\n' << std::flush;
    // a selection iteration is checkpointed first, so best.actor never comes from past the checkpoint
    const bool select = selection.Due(trainer.iteration());
    if (select || trainer.iteration() % settings.checkpoint_every == 0 ||
        trainer.iteration() == total_iterations)
      trainer.SaveCheckpoint(files.checkpoint);
    if (select) selection.Evaluate(trainer, progress);
  }

  // final evaluation: mean action and sampled actions, on seeds training never used
  result.iterations = trainer.iteration();
  result.steps = trainer.total_steps();
  result.episodes = trainer.total_episodes();
  result.train_seconds = LoggedSeconds(files.csv);
  result.steps_per_second =
      result.train_seconds > 0 ? static_cast<double>(result.steps) / result.train_seconds : 0;
  const uint64_t eval_seed = settings.seed + kEvalSeedOffset;
  auto evaluate = [&](const rl::Agent& policy, ReturnSummary* deterministic, ReturnSummary* stochastic) {
    Rng eval_rng(eval_seed);
    *deterministic = EvaluatePolicy(settings.env, policy, settings.eval_episodes, eval_seed, true, eval_rng);
    *stochastic = EvaluatePolicy(settings.env, policy, settings.eval_episodes, eval_seed, false, eval_rng);
  };
  result.selected = selection.has_best();
  if (result.selected) {
    // the chosen policy and the last one, both on the held-out seeds
    const rl::Agent best = LoadActorFile(files.best_actor);
    result.selected_iteration = selection.best_iteration();
    result.selection_mean = selection.best_mean();
    evaluate(best, &result.deterministic, &result.stochastic);
    evaluate(trainer.agent(), &result.last_deterministic, &result.last_stochastic);
    SaveActorFile(files.last_actor, trainer.agent());
    SaveActorFile(files.actor, best);
  } else {
    result.selected_iteration = result.iterations;
    evaluate(trainer.agent(), &result.deterministic, &result.stochastic);
    SaveActorFile(files.actor, trainer.agent());
  }

  // the actors first, then final.json, which marks the run finished
  WriteFileAtomically(files.final_json, ResultJson(settings, result));
  if (progress != nullptr) {
    *progress << "final: " << settings.env << " " << result.steps << " steps, deterministic return "
              << result.deterministic.mean << " +- " << result.deterministic.std << ", stochastic "
              << result.stochastic.mean << " +- " << result.stochastic.std;
    if (result.selected)
      *progress << " (the policy of iteration " << result.selected_iteration
                << ", chosen by selection; the last policy: " << result.last_deterministic.mean << " +- "
                << result.last_deterministic.std << ")";
    *progress << "; wrote " << files.actor << " and " << files.final_json << "\n";
  }
  return result;
}

}  // namespace evb::experts

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "core/base/check.h"
#include "learning/experts/actor_file.h"
#include "learning/experts/commands.h"
#include "learning/experts/demos.h"
#include "learning/experts/expert_training.h"
#include "core/io/npy.h"
#include "learning/rl/csv_log.h"
#include "learning/rl/ppo.h"
#include "learning/sim/locomotion.h"

namespace evb::experts {
namespace {

namespace fs = std::filesystem;

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<std::string> Lines(const std::string& path) {
  std::vector<std::string> lines;
  std::istringstream s(ReadText(path));
  for (std::string line; std::getline(s, line);) lines.push_back(line);
  return lines;
}

// the numbers of a flat JSON array field, e.g. "returns": [1, 2]
std::vector<double> JsonArray(const std::string& json, const std::string& key) {
  const size_t at = json.find("\"" + key + "\": [");
  EXPECT_NE(at, std::string::npos) << key;
  if (at == std::string::npos) return {};
  const size_t open = json.find('[', at), close = json.find(']', at);
  std::vector<double> values;
  std::stringstream s(json.substr(open + 1, close - open - 1));
  for (std::string cell; std::getline(s, cell, ',');) values.push_back(std::stod(cell));
  return values;
}

// runs a tool in-process, as its main would
int RunToolInProcess(int (*tool)(int, const char* const*, std::ostream&, std::ostream&),
                     std::vector<std::string> args, std::string* err_text = nullptr) {
  std::vector<const char*> argv;
  for (const std::string& a : args) argv.push_back(a.c_str());
  std::ostringstream out, err;
  const int rc = tool(static_cast<int>(argv.size()), argv.data(), out, err);
  if (err_text != nullptr) *err_text = err.str();
  return rc;
}

// a tiny Hopper run: 256-step batches, a small network, checkpoint every 2 iterations
ExpertSettings TinySettings(int iterations) {
  ExpertSettings s;
  s.env = "Hopper";
  s.batch = 256;
  s.steps = static_cast<int64_t>(iterations) * s.batch;
  s.hidden = {8};
  s.checkpoint_every = 2;
  s.eval_episodes = 2;
  return s;
}

// a fresh directory per test under the build tree
class ExpertToolsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(EVB_BINARY_DIR) / "experts_test" /
           (std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  fs::path dir_;
};

TEST_F(ExpertToolsTest, TinyRunWritesCheckpointLogActorAndFinal) {
  const RunFiles files(Path("run"));
  const ExpertResult r = TrainExpert(TinySettings(3), files.dir, nullptr);
  EXPECT_FALSE(r.resumed);
  EXPECT_EQ(r.iterations, 3);
  EXPECT_EQ(r.steps, 768);
  for (const std::string& f : {files.checkpoint, files.csv, files.actor, files.final_json, files.settings})
    EXPECT_TRUE(fs::exists(f)) << f;
  const std::vector<std::string> lines = Lines(files.csv);
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_EQ(lines[0].rfind("iteration,total_steps,", 0), 0u);
  // the final evaluation is reproducible from the actor file: deterministic returns match
  const std::string final_json = ReadText(files.final_json);
  const std::vector<double> det = JsonArray(final_json, "returns");
  ASSERT_EQ(det.size(), 2u);
  const rl::Agent actor = LoadActorFile(files.actor);
  Rng unused(0);
  const ReturnSummary again = EvaluatePolicy("Hopper", actor, 2, 1 + 1'000'000, true, unused);
  EXPECT_NEAR(again.returns[0], det[0], 1e-8 * std::abs(det[0]));
  EXPECT_NEAR(again.returns[1], det[1], 1e-8 * std::abs(det[1]));
  EXPECT_NEAR(again.mean, r.deterministic.mean, 1e-12);
}

TEST_F(ExpertToolsTest, ResumedRunContinuesCountersAndLog) {
  const RunFiles files(Path("run"));
  TrainExpert(TinySettings(2), files.dir, nullptr);
  // a larger budget on the same directory resumes at iteration 2
  std::ostringstream progress;
  const ExpertResult r = TrainExpert(TinySettings(4), files.dir, &progress);
  EXPECT_TRUE(r.resumed);
  EXPECT_EQ(r.iterations, 4);
  EXPECT_EQ(r.steps, 4 * 256);
  EXPECT_NE(progress.str().find("resuming " + files.dir + " at iteration 2"), std::string::npos)
      << progress.str();
  EXPECT_NE(progress.str().find("iter 3  steps 768"), std::string::npos) << progress.str();
  const std::vector<std::string> lines = Lines(files.csv);
  ASSERT_EQ(lines.size(), 5u);
  for (int i = 1; i <= 4; ++i)
    EXPECT_EQ(lines[i].rfind(std::to_string(i) + "," + std::to_string(256 * i) + ",", 0), 0u);
  EXPECT_EQ(lines[1].find("iteration"), std::string::npos);
  // a third call finds the run finished and changes nothing
  const std::string before = ReadText(files.final_json);
  const ExpertResult done = TrainExpert(TinySettings(4), files.dir, nullptr);
  EXPECT_TRUE(done.already_done);
  EXPECT_EQ(ReadText(files.final_json), before);
  EXPECT_EQ(Lines(files.csv).size(), 5u);
}

TEST_F(ExpertToolsTest, RowsLoggedAfterTheCheckpointAreRedoneNotRepeated) {
  const RunFiles files(Path("run"));
  TrainExpert(TinySettings(2), files.dir, nullptr);
  // what a kill between a logged iteration and its checkpoint leaves: an extra row, a half line
  {
    std::ofstream csv(files.csv, std::ios::app);
    csv << "3,768,0,0,nan,nan,0,0,0,0,0,0,0,0,0.5,1\n4,10";
  }
  fs::remove(files.final_json);
  std::ostringstream progress;
  TrainExpert(TinySettings(3), files.dir, &progress);
  EXPECT_NE(progress.str().find("cut 1 log rows after iteration 2"), std::string::npos) << progress.str();
  const std::vector<std::string> lines = Lines(files.csv);
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_EQ(lines[3].rfind("3,768,", 0), 0u);
  EXPECT_EQ(lines[3].find("0.5,1"), std::string::npos);  // the new row, not the stale one
}

TEST_F(ExpertToolsTest, OtherSettingsOnAnExistingDirectoryAreRefused) {
  const RunFiles files(Path("run"));
  TrainExpert(TinySettings(1), files.dir, nullptr);
  ExpertSettings other = TinySettings(1);
  other.learning_rate = 1e-3;
  try {
    TrainExpert(other, files.dir, nullptr);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("holds a run with other settings"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("learning_rate 0.001"), std::string::npos) << e.what();
  }
}

// a tiny run that evaluates its mean action after every iteration and keeps the best
ExpertSettings SelectingSettings(int iterations) {
  ExpertSettings s = TinySettings(iterations);
  s.select_every = 1;
  s.select_episodes = 2;
  return s;
}

TEST_F(ExpertToolsTest, SelectionKeepsTheBestEvaluatedPolicyAsTheExpert) {
  const RunFiles files(Path("run"));
  std::ostringstream progress;
  const ExpertResult r = TrainExpert(SelectingSettings(4), files.dir, &progress);
  ASSERT_TRUE(r.selected) << progress.str();
  const rl::CsvTable table = rl::ReadCsvTable(files.selection_csv);
  ASSERT_EQ(table.rows.size(), 4u);
  const std::vector<double> iterations = table.Numbers("iteration"), means = table.Numbers("mean");
  size_t best = 0;
  for (size_t i = 0; i < means.size(); ++i) {
    EXPECT_EQ(iterations[i], static_cast<double>(i + 1));
    if (means[i] > means[best]) best = i;
  }
  EXPECT_EQ(r.selected_iteration, static_cast<int64_t>(best + 1));
  EXPECT_EQ(r.selection_mean, means[best]);
  // expert.actor is that policy: on the selection seeds it scores the best row again
  const rl::Agent expert = LoadActorFile(files.actor);
  Rng unused(0);
  const ReturnSummary on_selection = EvaluatePolicy("Hopper", expert, 2, 1 + 2'000'000, true, unused);
  EXPECT_NEAR(on_selection.mean, means[best], 1e-9 * std::abs(means[best]));
  // the reported evaluation is the expert's on the held-out seeds, the last policy's is kept beside it
  const ReturnSummary held_out = EvaluatePolicy("Hopper", expert, 2, 1 + 1'000'000, true, unused);
  EXPECT_NEAR(held_out.mean, r.deterministic.mean, 1e-9 * std::abs(held_out.mean));
  const rl::Agent last = LoadActorFile(files.last_actor);
  const ReturnSummary last_held_out = EvaluatePolicy("Hopper", last, 2, 1 + 1'000'000, true, unused);
  EXPECT_NEAR(last_held_out.mean, r.last_deterministic.mean, 1e-9 * std::abs(last_held_out.mean));
  const std::string final_json = ReadText(files.final_json);
  EXPECT_NE(final_json.find("\"selection\": {\"every\": 1"), std::string::npos) << final_json;
  EXPECT_NE(final_json.find("\"iteration\": " + std::to_string(best + 1)), std::string::npos) << final_json;
  EXPECT_NE(final_json.find("\"last\": {\"iteration\": 4"), std::string::npos) << final_json;
  EXPECT_NE(ReadText(files.best_json).find("\"iteration\": " + std::to_string(best + 1)), std::string::npos);
  EXPECT_NE(progress.str().find("selection at iteration 4"), std::string::npos) << progress.str();
  EXPECT_NE(files.actor, files.last_actor);
}

TEST_F(ExpertToolsTest, SelectionResumesWithoutRepeatingOrLosingAnEvaluation) {
  // a run stopped after 2 iterations and killed (as it were) after its iteration-2 checkpoint but
  // before that evaluation's row, then resumed to 4; beside it the same run straight through
  // (no learning-rate schedule, so that the 2-iteration budget trains as the first half of the 4)
  auto settings = [](int iterations) {
    ExpertSettings s = SelectingSettings(iterations);
    s.anneal = false;
    return s;
  };
  const RunFiles straight(Path("straight")), resumed(Path("resumed"));
  TrainExpert(settings(4), straight.dir, nullptr);
  TrainExpert(settings(2), resumed.dir, nullptr);
  std::vector<std::string> lines = Lines(resumed.selection_csv);
  ASSERT_EQ(lines.size(), 3u);
  const std::string row2 = lines[2];
  {
    std::ofstream csv(resumed.selection_csv, std::ios::trunc);
    csv << lines[0] << "\n" << lines[1] << "\n";
  }
  fs::remove(resumed.final_json);
  std::ostringstream progress;
  const ExpertResult b = TrainExpert(settings(4), resumed.dir, &progress);
  EXPECT_TRUE(b.resumed);
  EXPECT_NE(progress.str().find("selection at iteration 2"), std::string::npos) << progress.str();
  // the missing evaluation is redone on the checkpointed policy (the same row), then 3 and 4 follow;
  // the iterations before the checkpoint match the straight run (after it they need not: a resumed
  // collector starts a new episode where the straight run went on with the one in progress)
  lines = Lines(resumed.selection_csv);
  ASSERT_EQ(lines.size(), 5u);
  EXPECT_EQ(lines[2], row2);
  const std::vector<std::string> straight_lines = Lines(straight.selection_csv);
  EXPECT_EQ(lines[1], straight_lines[1]);
  EXPECT_EQ(lines[2], straight_lines[2]);
  for (int i = 1; i <= 4; ++i) EXPECT_EQ(lines[i].rfind(std::to_string(i) + ",", 0), 0u) << lines[i];
  // the choice is the best row, and expert.actor is that policy
  const rl::CsvTable table = rl::ReadCsvTable(resumed.selection_csv);
  const std::vector<double> means = table.Numbers("mean");
  const size_t best = static_cast<size_t>(std::max_element(means.begin(), means.end()) - means.begin());
  EXPECT_EQ(b.selected_iteration, static_cast<int64_t>(best + 1));
  Rng unused(0);
  const ReturnSummary on_selection =
      EvaluatePolicy("Hopper", LoadActorFile(resumed.actor), 2, 1 + 2'000'000, true, unused);
  EXPECT_NEAR(on_selection.mean, means[best], 1e-9 * std::abs(means[best]));
}

TEST(ExpertSettingsTest, SelectionIsPinnedOnlyWhenOn) {
  ExpertSettings s = TinySettings(1);
  EXPECT_EQ(s.Describe().find("select"), std::string::npos);
  s.select_every = 20;
  EXPECT_NE(s.Describe().find("\nselect_every 20\nselect_episodes 10\n"), std::string::npos) << s.Describe();
  s.select_every = -1;
  EXPECT_THROW(s.Validate(), InputError);
}

TEST(ExpertSettingsTest, InitialLogStdIsPinnedOnlyWhenSet) {
  ExpertSettings s = TinySettings(1);
  EXPECT_EQ(s.Describe().find("init_log_std"), std::string::npos);
  s.init_log_std = -0.5;
  EXPECT_NE(s.Describe().find("\ninit_log_std -0.5\n"), std::string::npos) << s.Describe();
}

TEST_F(ExpertToolsTest, TrainExpertToolRejectsBadArguments) {
  std::string err;
  EXPECT_EQ(RunToolInProcess(RunTrainExpert, {"train_expert"}, &err), 2);
  EXPECT_NE(err.find("missing ENV"), std::string::npos) << err;
  EXPECT_EQ(RunToolInProcess(RunTrainExpert, {"train_expert", "Ant", "--out", Path("a")}, &err), 2);
  EXPECT_NE(err.find("Hopper"), std::string::npos) << err;
  EXPECT_EQ(
      RunToolInProcess(RunTrainExpert, {"train_expert", "Hopper", "--algo", "sac", "--out", Path("a")}, &err),
      2);
  EXPECT_NE(err.find("--algo must be ppo or trpo, got 'sac'"), std::string::npos) << err;
  EXPECT_EQ(RunToolInProcess(RunTrainExpert,
                             {"train_expert", "Hopper", "--hidden", "64,x", "--out", Path("a")}, &err),
            2);
  EXPECT_NE(err.find("--hidden takes widths"), std::string::npos) << err;
  EXPECT_EQ(
      RunToolInProcess(RunTrainExpert, {"train_expert", "Hopper", "--steps", "0", "--out", Path("a")}, &err),
      2);
  EXPECT_NE(err.find("--steps must be at least 1"), std::string::npos) << err;
  EXPECT_EQ(
      RunToolInProcess(RunTrainExpert, {"train_expert", "Hopper", "--bogus", "1", "--out", Path("a")}, &err),
      2);
  EXPECT_NE(err.find("bogus"), std::string::npos) << err;
  EXPECT_EQ(
      RunToolInProcess(
          RunTrainExpert,
          {"train_expert", "Hopper", "--algo", "trpo", "--target-kl", "0.02", "--out", Path("a")}, &err),
      2);
  EXPECT_NE(err.find("--target-kl applies to PPO only"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(Path("a")));
}

// a random HalfCheetah policy: episodes never terminate, so every one is 1000 steps
std::string WriteRandomActor(const std::string& path, const std::string& env_name) {
  const std::unique_ptr<sim::Environment> env = sim::MakeEnvironment(env_name);
  const rl::Agent agent =
      rl::Agent::Make(env->obs_dim(), env->act_dim(), rl::PpoPolicyOptions(), rl::PpoValueOptions(), 7);
  SaveActorFile(path, agent);
  return path;
}

TEST_F(ExpertToolsTest, CollectDemosWritesTheBundledLayoutAndReplayableReturns) {
  const std::string actor = WriteRandomActor(Path("cheetah.actor"), "HalfCheetah");
  const std::string prefix = Path("demo");
  std::string err;
  ASSERT_EQ(RunToolInProcess(RunCollectDemos,
                             {"collect_demos", "--actor", actor, "--env", "HalfCheetah", "--episodes", "2",
                              "--out", prefix, "--seed", "5"},
                             &err),
            0)
      << err;
  // float64, C order, (2000, 17) and (2000, 6): the .npy header says so
  const std::string header = ReadText(prefix + ".observations.npy").substr(0, 128);
  EXPECT_NE(header.find("'descr': '<f8'"), std::string::npos) << header;
  EXPECT_NE(header.find("'fortran_order': False"), std::string::npos) << header;
  EXPECT_NE(header.find("(2000, 17)"), std::string::npos) << header;
  const RowMatrix obs = ReadNpy(prefix + ".observations.npy");
  const RowMatrix act = ReadNpy(prefix + ".actions.npy");
  ASSERT_EQ(obs.rows(), 2000);
  ASSERT_EQ(act.rows(), 2000);
  ASSERT_EQ(act.cols(), 6);
  // raw samples: a policy with std 1 goes outside the control range
  EXPECT_GT(act.cwiseAbs().maxCoeff(), 1.0);
  // re-scoring: reset with each trajectory's seed and replay its actions; the observations and
  // the true returns are those written
  const std::string sidecar = ReadText(prefix + ".json");
  const std::vector<double> returns = JsonArray(sidecar, "returns");
  const std::vector<double> seeds = JsonArray(sidecar, "reset_seeds");
  ASSERT_EQ(returns.size(), 2u);
  ASSERT_EQ(seeds.size(), 2u);
  EXPECT_EQ(seeds[0], 5);
  EXPECT_EQ(seeds[1], 6);
  const std::unique_ptr<sim::Environment> env = sim::MakeEnvironment("HalfCheetah");
  for (int k = 0; k < 2; ++k) {
    Vector o = env->Reset(static_cast<uint64_t>(seeds[k]));
    double total = 0.0;
    for (int t = 0; t < 1000; ++t) {
      const Eigen::Index row = 1000 * k + t;
      ASSERT_EQ((o.transpose() - obs.row(row)).cwiseAbs().maxCoeff(), 0.0) << "row " << row;
      sim::StepResult r = env->Step(act.row(row).transpose());
      total += r.reward;
      EXPECT_EQ(r.truncated, t == 999);
      o = r.observation;
    }
    EXPECT_NEAR(total, returns[k], 1e-9 * std::abs(total));
  }
}

TEST_F(ExpertToolsTest, DeterministicDemosRecordTheMeanAction) {
  const std::string actor_path = WriteRandomActor(Path("cheetah.actor"), "HalfCheetah");
  const rl::Agent agent = LoadActorFile(actor_path);
  DemoOptions o;
  o.env = "HalfCheetah";
  o.episodes = 1;
  o.deterministic = true;
  const DemoSet demos = CollectDemos(o, agent);
  ASSERT_EQ(demos.kept.size(), 1u);
  const Episode& e = demos.kept[0];
  ASSERT_EQ(e.length, 1000);
  for (int t = 0; t < e.length; t += 97)
    EXPECT_EQ((agent.MeanAction(e.obs.row(t).transpose()).transpose() - e.act.row(t)).cwiseAbs().maxCoeff(),
              0.0);
}

TEST_F(ExpertToolsTest, ShortEpisodesAreLeftOutUnlessKept) {
  // a random Hopper policy falls within a few dozen steps
  const rl::Agent agent = LoadActorFile(WriteRandomActor(Path("hopper.actor"), "Hopper"));
  DemoOptions o;
  o.env = "Hopper";
  o.episodes = 2;
  o.max_attempts = 3;
  try {
    CollectDemos(o, agent);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("only 0 of 3 episodes of Hopper ran the full 1000 steps"),
              std::string::npos)
        << e.what();
  }
  // kept: the lengths in the sidecar add up to the rows
  o.keep_short = true;
  const DemoSet demos = CollectDemos(o, agent);
  const std::string prefix = Path("short");
  WriteDemos(prefix, o, "hopper.actor", demos);
  const std::string sidecar = ReadText(prefix + ".json");
  const std::vector<double> lengths = JsonArray(sidecar, "lengths");
  ASSERT_EQ(lengths.size(), 2u);
  EXPECT_LT(lengths[0], 1000);
  EXPECT_EQ(ReadNpy(prefix + ".observations.npy").rows(), static_cast<Eigen::Index>(lengths[0] + lengths[1]));
  EXPECT_EQ(JsonArray(sidecar, "terminated"), (std::vector<double>{1, 1}));
}

TEST_F(ExpertToolsTest, CollectDemosRejectsBadArgumentsAndFiles) {
  std::string err;
  EXPECT_EQ(RunToolInProcess(RunCollectDemos, {"collect_demos", "--env", "Hopper", "--out", Path("x")}, &err),
            2);
  EXPECT_NE(err.find("missing --actor"), std::string::npos) << err;
  EXPECT_EQ(
      RunToolInProcess(
          RunCollectDemos,
          {"collect_demos", "--actor", Path("none.actor"), "--env", "Hopper", "--out", Path("x")}, &err),
      2);
  EXPECT_NE(err.find("cannot open the actor file"), std::string::npos) << err;
  // a flipped byte fails the checksum
  const std::string actor = WriteRandomActor(Path("hopper.actor"), "Hopper");
  std::string bytes = ReadText(actor);
  bytes[bytes.size() / 2] ^= 0x10;
  std::ofstream(Path("bad.actor"), std::ios::binary) << bytes;
  EXPECT_EQ(RunToolInProcess(
                RunCollectDemos,
                {"collect_demos", "--actor", Path("bad.actor"), "--env", "Hopper", "--out", Path("x")}, &err),
            2);
  EXPECT_NE(err.find("checksum"), std::string::npos) << err;
  // a Hopper actor on Walker2d, and a bad episode count
  EXPECT_EQ(
      RunToolInProcess(RunCollectDemos,
                       {"collect_demos", "--actor", actor, "--env", "Walker2d", "--out", Path("x")}, &err),
      2);
  EXPECT_NE(err.find("another environment"), std::string::npos) << err;
  EXPECT_EQ(RunToolInProcess(
                RunCollectDemos,
                {"collect_demos", "--actor", actor, "--env", "Hopper", "--episodes", "0", "--out", Path("x")},
                &err),
            2);
  EXPECT_NE(err.find("--episodes must be at least 1"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(Path("x.observations.npy")));
}

}  // namespace
}  // namespace evb::experts

// reward_load: a load generator for reward_server. W client processes (this program started W
// times), each with C requests in flight, send batches of expert-like rows for a fixed time,
// closed loop or at an offered rate; it reports offered and achieved rows/s and requests/s,
// latency percentiles split into server queue, server compute and transport, and the retries,
// rejections and losses. --in-process scores the same batches in this process instead (what
// reward_score does), for the transport's efficiency.
#include <unistd.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <memory>
#include <mutex>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include "client/reward_client.h"
#include "core/base/check.h"
#include "core/metrics.h"
#include "core/model.h"
#include "tools/cli/child_process.h"
#include "core/model_file.h"
#include "core/io/npy.h"
#include "tools/client_commands.h"
#include "client/client_options.h"

namespace evb::tools {

namespace {
constexpr const char* kUsage =
    "usage: reward_load (--model NAME | --in-process MODEL_FILE) --obs O.npy --act A.npy\n"
    "                   [--batch-rows N] [--processes W] [--concurrency C] [--rate R] [--seconds S]\n"
    "                   [--warmup-ms MS] [--noise X] [--seed S] [--label L] [--json]\n"
    "                   [--latencies-out L.npy] [--self PATH]\n"
    "W client processes (default 1; up to 64) each keep up to C requests of N rows in flight (C caller\n"
    "threads, default 2) for S seconds after a warm-up that is not counted. Without --rate each thread\n"
    "sends its next request as soon as the last is answered (closed loop: the achieved rate is the\n"
    "capacity); with --rate R the W*C threads share a schedule of R requests/s in total (open loop:\n"
    "a thread that falls behind sends at once, so achieved < offered shows saturation). Rows are\n"
    "windows of the given rows with Gaussian noise of X column standard deviations on the actions.\n"
    "Latency is first send to accepted reply; queue and compute are the server's own figures from\n"
    "the reply, transport the rest (encoding, the network, both LCM loops). A request with no\n"
    "answer by its deadline is lost. --in-process scores the same batches with the model file in\n"
    "this process (C threads) instead of through the server. --latencies-out writes every counted\n"
    "request's (latency, queue, compute) in ms. --self: this program's path for W > 1 (default:\n"
    "reward_load next to the running program). Exit 3 when any request was lost or failed.\n";

// a fixed pool of batches, so generation stays out of the timed loop
struct Batch {
  RowMatrix obs, act, rows;
};

std::vector<Batch> MakeBatches(const RowMatrix& obs, const RowMatrix& act, int rows, double noise,
                               uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const Vector sd =
      ((act.rowwise() - act.colwise().mean()).array().square().colwise().mean()).sqrt().matrix().transpose();
  std::vector<Batch> pool(8);
  for (Batch& b : pool) {
    b.obs.resize(rows, obs.cols());
    b.act.resize(rows, act.cols());
    // a random contiguous window, wrapping around the end
    const Eigen::Index start = static_cast<Eigen::Index>(rng() % static_cast<uint64_t>(obs.rows()));
    for (Eigen::Index i = 0; i < rows; ++i) {
      const Eigen::Index src = (start + i) % obs.rows();
      b.obs.row(i) = obs.row(src);
      for (Eigen::Index j = 0; j < act.cols(); ++j) b.act(i, j) = act(src, j) + noise * sd[j] * gauss(rng);
    }
    b.rows = ConcatRows(b.obs, b.act);
  }
  return pool;
}

// what one process measured: samples (latency, queue, compute in ms) and counters
struct Outcome {
  RowMatrix samples;  // n x 3
  double seconds = 0;
  int64_t late = 0;  // of the counted sends, those that went out behind their schedule
  int64_t retries = 0, overloaded = 0, lost = 0, failed = 0;
  std::string first_failure;
};

// the counters travel from a child to its parent as one .npy row next to the samples
constexpr int kCounterColumns = 6;
RowMatrix CountersRow(const Outcome& o) {
  RowMatrix c(1, kCounterColumns);
  c << o.seconds, static_cast<double>(o.late), static_cast<double>(o.retries),
      static_cast<double>(o.overloaded), static_cast<double>(o.lost), static_cast<double>(o.failed);
  return c;
}
void AddCounters(const RowMatrix& c, Outcome* o) {
  EVB_THROW_UNLESS(c.rows() == 1 && c.cols() == kCounterColumns, "a load process wrote a malformed report");
  o->seconds = std::max(o->seconds, c(0, 0));
  o->late += static_cast<int64_t>(c(0, 1));
  o->retries += static_cast<int64_t>(c(0, 2));
  o->overloaded += static_cast<int64_t>(c(0, 3));
  o->lost += static_cast<int64_t>(c(0, 4));
  o->failed += static_cast<int64_t>(c(0, 5));
}

struct Settings {
  std::string model_name, model_file;
  long long batch_rows = 1000, concurrency = 2;
  double rate = 0;  // requests/s for this process; 0: closed loop
  double seconds = 5;
  long long warmup_ms = 500;
};

// C threads of this process against the server (client) or the model (in process)
Outcome RunThreads(const Settings& s, const std::vector<Batch>& pool, const RewardModel* model,
                   client::RewardClient* client) {
  using Clock = std::chrono::steady_clock;
  const auto begin = Clock::now();
  const auto counted_from = begin + std::chrono::milliseconds(s.warmup_ms);
  const auto end =
      counted_from + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s.seconds));
  // open loop: thread t owns the slots t, t + C, t + 2C, ... of one schedule at `rate`
  const auto slot =
      s.rate > 0 ? std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / s.rate))
                 : Clock::duration::zero();
  std::mutex mutex;
  std::vector<std::array<double, 3>> samples;
  Outcome out;
  std::atomic<int64_t> late{0}, retries{0}, overloaded{0}, lost{0}, failed{0};
  std::vector<std::thread> threads;
  for (long long t = 0; t < s.concurrency; ++t) {
    threads.emplace_back([&, t] {
      for (int64_t k = t;; k += s.concurrency) {
        auto sent = Clock::now();
        bool behind = false;
        if (s.rate > 0) {
          const auto due = begin + slot * k;
          if (due >= end) return;
          if (sent < due) {
            std::this_thread::sleep_until(due);
            sent = Clock::now();
          } else {
            behind = sent - due > slot;
          }
        }
        if (sent >= end) return;
        const bool counted = sent >= counted_from;
        const Batch& b = pool[static_cast<size_t>(k) % pool.size()];
        std::array<double, 3> sample{0, 0, 0};
        if (model) {
          Vector omega, reward;
          model->Score(b.rows, &omega, &reward);
          sample[0] = sample[2] = std::chrono::duration<double, std::milli>(Clock::now() - sent).count();
        } else {
          const client::ScoreResult r = client->Score(s.model_name, b.obs, b.act);
          if (counted) {
            retries += r.attempts - 1;
            overloaded += r.overloaded_replies;
          }
          if (!r.ok()) {
            const bool is_lost = r.status == client::ScoreStatus::kDeadlineExceeded;
            {
              std::lock_guard<std::mutex> lock(mutex);
              if (out.first_failure.empty())
                out.first_failure = std::string(client::ScoreStatusName(r.status)) + ": " + r.error;
            }
            ++(is_lost ? lost : failed);
            if (!is_lost) return;  // refused input: sending more of it would not help
            continue;
          }
          sample = {r.latency_us * 1e-3, r.queue_us * 1e-3, r.compute_us * 1e-3};
        }
        if (counted) {
          if (behind) ++late;
          std::lock_guard<std::mutex> lock(mutex);
          samples.push_back(sample);
        }
      }
    });
  }
  for (auto& t : threads) t.join();
  out.seconds = std::chrono::duration<double>(Clock::now() - counted_from).count();
  out.late = late, out.retries = retries, out.overloaded = overloaded, out.lost = lost, out.failed = failed;
  out.samples.resize(static_cast<Eigen::Index>(samples.size()), 3);
  for (size_t i = 0; i < samples.size(); ++i)
    for (int j = 0; j < 3; ++j)
      out.samples(static_cast<Eigen::Index>(i), j) = samples[i][static_cast<size_t>(j)];
  return out;
}

// the options a child gets: ours minus what the parent handles, plus its share
std::vector<std::string> ChildArgv(int argc, const char* const* argv, const std::string& self, int k,
                                   int processes, double rate, uint64_t seed, const std::string& report) {
  static const std::set<std::string> parent_only = {"processes",     "rate",  "seed", "json",
                                                    "latencies-out", "label", "self", "client-id"};
  std::vector<std::string> out = {self};
  std::string client_id;
  for (int i = 1; i < argc; ++i) {
    std::string name = std::string(argv[i]).substr(2), value;
    bool has_value = false;
    if (const auto eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1), name = name.substr(0, eq), has_value = true;
    } else if (i + 1 < argc && std::string(argv[i + 1]).rfind("--", 0) != 0) {
      value = argv[++i], has_value = true;
    }
    if (name == "client-id") client_id = value;
    if (parent_only.count(name)) continue;
    out.push_back("--" + name);
    if (has_value) out.push_back(value);
  }
  out.insert(out.end(), {"--processes", "1", "--seed", std::to_string(seed + static_cast<uint64_t>(k)),
                         "--child-report", report});
  if (rate > 0) out.insert(out.end(), {"--rate", FormatNumber(rate / processes)});
  if (!client_id.empty()) out.insert(out.end(), {"--client-id", client_id + "-" + std::to_string(k)});
  return out;
}

std::string FirstErrorLine(const std::string& log_path) {
  std::ifstream in(log_path);
  std::string line;
  while (std::getline(in, line))
    if (line.find("error") != std::string::npos) return line;
  return "(no error in " + log_path + ")";
}
}  // namespace

int RunRewardLoad(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  return RunTool(
      "reward_load", std::string(kUsage) + kClientOptionsUsage, argc, argv, out, err, [&](Args& args) {
        Settings s;
        s.model_name = args.TakeString("model", "");
        s.model_file = args.TakeString("in-process", "");
        EVB_THROW_UNLESS(s.model_name.empty() != s.model_file.empty(),
                         "give exactly one of --model NAME (through the server) and --in-process MODEL_FILE");
        const std::string obs_path = args.TakeRequired("obs", "observations .npy to draw rows from");
        const std::string act_path = args.TakeRequired("act", "actions .npy to draw rows from");
        s.batch_rows = args.TakeInt("batch-rows", 1000);
        const long long processes = args.TakeInt("processes", 1);
        s.concurrency = args.TakeInt("concurrency", 2);
        const double rate = args.TakeDouble("rate", 0.0);
        s.seconds = args.TakeDouble("seconds", 5.0);
        s.warmup_ms = args.TakeInt("warmup-ms", 500);
        const double noise = args.TakeDouble("noise", 0.1);
        const auto seed = static_cast<uint64_t>(args.TakeInt("seed", 1));
        const std::string label = args.TakeString("label", "");
        const std::string latencies_out = args.TakeString("latencies-out", "");
        const std::string self = args.TakeString("self", SiblingProgram("reward_load"));
        const std::string child_report = args.TakeString("child-report", "");  // internal: a child's files
        const bool json = args.TakeFlag("json");
        const client::ClientConfig config = TakeClientOptions(
            args, static_cast<int>(std::max(1LL, s.concurrency)), std::chrono::milliseconds(30000));
        const auto thread_limit = args.TakeThreadLimit();
        args.RejectRest("reward_load");
        EVB_THROW_UNLESS(s.batch_rows > 0 && s.batch_rows <= (1 << 20),
                         "--batch-rows must be in [1, 1048576], got " << s.batch_rows);
        EVB_THROW_UNLESS(processes > 0 && processes <= 64,
                         "--processes must be in [1, 64], got " << processes);
        EVB_THROW_UNLESS(s.concurrency > 0 && s.concurrency <= 256,
                         "--concurrency must be in [1, 256], got " << s.concurrency);
        EVB_THROW_UNLESS(rate >= 0, "--rate must be >= 0 (0: closed loop), got " << rate);
        EVB_THROW_UNLESS(s.seconds > 0, "--seconds must be positive, got " << s.seconds);
        EVB_THROW_UNLESS(s.warmup_ms >= 0, "--warmup-ms must be >= 0");
        EVB_THROW_UNLESS(noise >= 0, "--noise must be >= 0, got " << noise);

        const RowMatrix obs = ReadNpy(obs_path), act = ReadNpy(act_path);
        EVB_THROW_UNLESS(obs.rows() == act.rows() && obs.rows() > 0,
                         obs_path << " and " << act_path << " must have the same, non-zero, number of rows");
        std::unique_ptr<RewardModel> model;
        if (!s.model_file.empty()) {
          model = std::make_unique<RewardModel>(LoadModel(s.model_file));
          EVB_THROW_UNLESS(model->info().obs_dim == obs.cols() && model->info().act_dim == act.cols(),
                           s.model_file << " takes obs_dim " << model->info().obs_dim << " and act_dim "
                                        << model->info().act_dim << ", the rows have " << obs.cols()
                                        << " and " << act.cols());
        }

        Outcome o;
        if (processes == 1) {
          s.rate = rate;
          const std::vector<Batch> pool = MakeBatches(obs, act, static_cast<int>(s.batch_rows), noise, seed);
          std::unique_ptr<client::RewardClient> client;
          if (!model) client = std::make_unique<client::RewardClient>(config);
          o = RunThreads(s, pool, model.get(), client.get());
          if (!child_report.empty()) {  // a child: the parent merges, and prints
            WriteNpy(child_report + ".samples.npy", o.samples);
            WriteNpy(child_report + ".counters.npy", CountersRow(o));
            if (!o.first_failure.empty())
              err << "reward_load: error: first failure: " << o.first_failure << "\n";
            return o.lost + o.failed > 0 ? 3 : 0;
          }
        } else {
          char dir_template[] = "/tmp/reward_load.XXXXXX";
          EVB_THROW_UNLESS(::mkdtemp(dir_template) != nullptr, "cannot make a temporary directory in /tmp");
          const std::string dir = dir_template;
          std::vector<std::unique_ptr<ChildProcess>> children;
          for (int k = 0; k < processes; ++k) {
            const std::string report = dir + "/" + std::to_string(k);
            children.push_back(std::make_unique<ChildProcess>(
                ChildArgv(argc, argv, self, k, static_cast<int>(processes), rate, seed, report),
                report + ".log"));
          }
          std::vector<RowMatrix> parts;
          std::string problems;
          for (int k = 0; k < processes; ++k) {
            const std::string report = dir + "/" + std::to_string(k);
            const int code = children[static_cast<size_t>(k)]->Wait();
            std::ifstream counters_file(report + ".counters.npy");
            if (!counters_file) {  // it never got to measuring
              problems += "\n  process " + std::to_string(k) + " exited " + std::to_string(code) + ": " +
                          FirstErrorLine(report + ".log");
              continue;
            }
            AddCounters(ReadNpy(report + ".counters.npy"), &o);
            parts.push_back(ReadNpy(report + ".samples.npy"));
            if (code != 0 && o.first_failure.empty()) o.first_failure = FirstErrorLine(report + ".log");
          }
          std::system(("rm -rf '" + dir + "'").c_str());
          EVB_THROW_UNLESS(problems.empty(), "load processes failed to run:" << problems);
          Eigen::Index n = 0;
          for (const auto& p : parts) n += p.rows();
          o.samples.resize(n, 3);
          n = 0;
          for (const auto& p : parts) {
            if (p.rows() > 0) o.samples.middleRows(n, p.rows()) = p;
            n += p.rows();
          }
        }

        // report: the processes ran side by side, each for `seconds` after its warm-up
        const Eigen::Index n = o.samples.rows();
        if (!latencies_out.empty()) WriteNpy(latencies_out, o.samples);
        const Vector lat = n ? Vector(o.samples.col(0)) : Vector();
        const Vector queue = n ? Vector(o.samples.col(1)) : Vector();
        const Vector compute = n ? Vector(o.samples.col(2)) : Vector();
        const Vector transport = n ? Vector((lat - queue - compute).cwiseMax(0.0)) : Vector();
        const auto q = [&](const Vector& v, double p) { return v.size() ? Quantile(v, p) : 0.0; };
        const double elapsed = std::max(o.seconds, 1e-9);
        const double achieved = static_cast<double>(n) / elapsed;
        const double offered = rate > 0 ? rate : achieved;
        JsonObject j;
        if (!label.empty()) j.Add("label", label);
        j.Add("mode", model ? "in-process" : "server").Add("model", model ? s.model_file : s.model_name);
        j.Add("batch_rows", s.batch_rows).Add("processes", processes).Add("concurrency", s.concurrency);
        j.Add("open_loop", rate > 0 ? 1 : 0).Add("seconds", elapsed);
        j.Add("offered_requests_per_s", offered).Add("requests_per_s", achieved);
        j.Add("offered_rows_per_s", offered * static_cast<double>(s.batch_rows));
        j.Add("rows_per_s", achieved * static_cast<double>(s.batch_rows));
        j.Add("requests", static_cast<long long>(n)).Add("rows", static_cast<long long>(n * s.batch_rows));
        j.Add("late", static_cast<long long>(o.late));
        for (const auto& [name, v] : std::vector<std::pair<std::string, const Vector*>>{
                 {"latency", &lat}, {"queue", &queue}, {"compute", &compute}, {"transport", &transport}}) {
          j.Add(name + "_p50_ms", q(*v, 0.5))
              .Add(name + "_p90_ms", q(*v, 0.9))
              .Add(name + "_p99_ms", q(*v, 0.99));
          j.Add(name + "_max_ms", v->size() ? v->maxCoeff() : 0.0);
        }
        j.Add("retries", static_cast<long long>(o.retries))
            .Add("overloaded", static_cast<long long>(o.overloaded));
        j.Add("lost", static_cast<long long>(o.lost)).Add("failures", static_cast<long long>(o.failed));
        if (json) {
          out << j.str() << "\n";
        } else {
          out << std::setprecision(4) << "reward_load" << (label.empty() ? "" : " " + label) << ": "
              << (model ? "in-process" : "server") << ", " << s.batch_rows << " rows, " << processes
              << " process(es) x " << s.concurrency << " in flight"
              << (rate > 0 ? ", offered " + FormatNumber(rate) + " requests/s" : std::string(", closed loop"))
              << ": " << achieved * static_cast<double>(s.batch_rows) << " rows/s, " << achieved
              << " requests/s; latency p50 " << q(lat, 0.5) << " ms, p90 " << q(lat, 0.9) << " ms, p99 "
              << q(lat, 0.99) << " ms (p50 queue " << q(queue, 0.5) << ", compute " << q(compute, 0.5)
              << ", transport " << q(transport, 0.5) << " ms); retries " << o.retries << ", overloaded "
              << o.overloaded << ", lost " << o.lost << ", failures " << o.failed << "\n";
        }
        if (o.lost + o.failed > 0) {
          err << "reward_load: " << o.lost << " requests lost, " << o.failed
              << " failed; first: " << o.first_failure << "\n";
          return 3;
        }
        return 0;
      });
}

}  // namespace evb::tools

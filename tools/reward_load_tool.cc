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
#include <condition_variable>
#include <functional>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "client/reward_client.h"
#include "core/base/check.h"
#include "core/base/random.h"
#include "core/metrics.h"
#include "core/model.h"
#include "tools/cli/child_process.h"
#include "core/model_file.h"
#include "core/io/npy.h"
#include "tools/cli/json.h"
#include "tools/client_commands.h"
#include "client/client_options.h"

namespace evb::tools {

namespace {
constexpr const char* kAbout =
    "reward_load: a load generator for reward_server (--model NAME), or for a model file in this process\n"
    "(--in-process MODEL_FILE). W client processes (default 1; up to 64) each keep up to C requests of N\n"
    "rows in flight (default 2) for S seconds after a warm-up that is not counted. Without --rate each of\n"
    "the C sends its next request as soon as it is answered, from the reply's callback (closed loop, one\n"
    "thread: the achieved rate is the capacity); with --rate R, one thread per process sends on a\n"
    "schedule of R requests/s in total, at most C unanswered (open loop: a request due while C are\n"
    "unanswered goes when one is answered, so achieved < offered shows saturation; --in-process: C\n"
    "threads share the schedule). Rows are windows of the given rows with Gaussian noise of X column\n"
    "standard deviations on the actions. Latency is first send to accepted reply; queue and compute are\n"
    "the server's own figures from the reply, transport the rest (encoding, the network, both LCM loops);\n"
    "reply_wait, part of the transport, is the time the reply waited in the client's own reply port\n"
    "before the client read it (this host's scheduling of the client; counted over the replies read off a\n"
    "reply port). A request with no answer by its deadline is lost. --in-process scores the same batches\n"
    "with the model file in this process (C threads) instead of through the server. --latencies-out\n"
    "writes every counted request's (latency, queue, compute, reply wait or -1) in ms. --self: this\n"
    "program's path for W > 1 (default: reward_load next to the running program). Exit 3 when any request\n"
    "was lost or failed.";

// a fixed pool of batches, so generation stays out of the timed loop
struct Batch {
  RowMatrix obs, act, rows;
};

std::vector<Batch> MakeBatches(const RowMatrix& obs, const RowMatrix& act, int rows, double noise,
                               uint64_t seed) {
  Rng rng(seed);
  const Vector sd =
      ((act.rowwise() - act.colwise().mean()).array().square().colwise().mean()).sqrt().matrix().transpose();
  std::vector<Batch> pool(8);
  for (Batch& b : pool) {
    b.obs.resize(rows, obs.cols());
    b.act.resize(rows, act.cols());
    // a random contiguous window, wrapping around the end
    const Eigen::Index start = static_cast<Eigen::Index>(UniformBelow(rng, static_cast<uint64_t>(obs.rows())));
    for (Eigen::Index i = 0; i < rows; ++i) {
      const Eigen::Index src = (start + i) % obs.rows();
      b.obs.row(i) = obs.row(src);
      for (Eigen::Index j = 0; j < act.cols(); ++j) b.act(i, j) = act(src, j) + noise * sd[j] * StandardNormal(rng);
    }
    b.rows = ConcatRows(b.obs, b.act);
  }
  return pool;
}

// one request's times in ms: latency, server queue, server compute, and the reply's wait in the
// client's port (-1: not known, a reply read through the shared reply URL)
constexpr int kSampleColumns = 4;
using Sample = std::array<double, kSampleColumns>;

Sample SampleOf(const client::ScoreResult& r) {
  return {r.latency_us * 1e-3, r.queue_us * 1e-3, r.compute_us * 1e-3,
          r.reply_wait_us < 0 ? -1.0 : r.reply_wait_us * 1e-3};
}

RowMatrix SampleMatrix(const std::vector<Sample>& samples) {
  RowMatrix m(static_cast<Eigen::Index>(samples.size()), kSampleColumns);
  for (size_t i = 0; i < samples.size(); ++i)
    for (int j = 0; j < kSampleColumns; ++j)
      m(static_cast<Eigen::Index>(i), j) = samples[i][static_cast<size_t>(j)];
  return m;
}

// what one process measured: samples (latency, queue, compute, reply wait in ms) and counters
struct Outcome {
  RowMatrix samples;  // n x kSampleColumns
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
  std::vector<Sample> samples;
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
        Sample sample{0, 0, 0, -1};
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
          sample = SampleOf(r);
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
  out.samples = SampleMatrix(samples);
  return out;
}

// a counted reply of a callback-driven loop (Chain, Paced): its retries and overloaded replies,
// then its latency sample or its failure
void CountReply(const client::ScoreResult& r, Outcome* o, std::vector<Sample>* samples) {
  o->retries += r.attempts - 1;
  o->overloaded += r.overloaded_replies;
  if (r.ok()) {
    samples->push_back(SampleOf(r));
    return;
  }
  if (o->first_failure.empty()) o->first_failure = std::string(client::ScoreStatusName(r.status)) + ": " + r.error;
  ++(r.status == client::ScoreStatus::kDeadlineExceeded ? o->lost : o->failed);
}

// closed loop through the server from one thread: C requests in flight, each sent by the
// callback of the one before it (on the client's reply thread). The threaded loop above also
// wakes a caller thread per reply, about half of this process's CPU per request (43 against 20 us, 1-row requests) in the
// colocated benchmarks; here the load generator costs little beside the client library itself.
// The state is shared with the callbacks, so the last one may still hold it while we return.
class Chain : public std::enable_shared_from_this<Chain> {
 public:
  using Clock = std::chrono::steady_clock;
  Chain(const Settings& s, const std::vector<Batch>& pool, client::RewardClient* client)
      : s_(s), pool_(pool), client_(client), counted_from_(Clock::now() + std::chrono::milliseconds(s.warmup_ms)),
        end_(counted_from_ + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s.seconds))) {}

  Outcome Run() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      live_ = s_.concurrency;
    }
    for (long long t = 0; t < s_.concurrency; ++t) Send();
    std::unique_lock<std::mutex> lock(mutex_);
    idle_.wait(lock, [&] { return live_ == 0; });
    out_.seconds = std::chrono::duration<double>(Clock::now() - counted_from_).count();
    out_.samples = SampleMatrix(samples_);
    return out_;
  }

 private:
  // under mutex_: one chain ended
  void End() {
    if (--live_ == 0) idle_.notify_all();
  }

  void Send() {
    const auto sent = Clock::now();
    size_t k = 0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (sent >= end_) return End();
      k = static_cast<size_t>(next_++) % pool_.size();
    }
    const Batch& b = pool_[k];
    client_->ScoreAsync(s_.model_name, b.obs, b.act, [self = shared_from_this(), sent](client::ScoreResult r) {
      {
        std::lock_guard<std::mutex> lock(self->mutex_);
        Outcome& o = self->out_;
        if (sent >= self->counted_from_) {
          CountReply(r, &o, &self->samples_);
        }
        // refused input: sending more of it would not help
        if (!r.ok() && r.status != client::ScoreStatus::kDeadlineExceeded) return self->End();
      }
      self->Send();
    });
  }

  const Settings& s_;
  const std::vector<Batch>& pool_;
  client::RewardClient* client_;
  const Clock::time_point counted_from_, end_;
  std::mutex mutex_;
  std::condition_variable idle_;
  std::vector<Sample> samples_;
  Outcome out_;
  int64_t next_ = 0;  // the next batch of the pool
  long long live_ = 0;
};

// open loop through the server from one sender thread: each request of the schedule (rate per
// second) sent by ScoreAsync at its time and taken by its callback on the client's reply thread,
// at most C in flight (a request due while C are unanswered goes when one is answered, and
// counts as late if that is more than one slot after its time). The threaded loop above wakes a
// caller thread per reply besides the client's reply thread: on the 2-core machine eight such
// processes at half the closed loop's saturation left the cores about 1% idle (perf, 2026-12-24),
// so the server's latency under load measured mostly the load generator. Latency is from the
// actual send, as in the threaded loop.
class Paced : public std::enable_shared_from_this<Paced> {
 public:
  using Clock = std::chrono::steady_clock;
  Paced(const Settings& s, const std::vector<Batch>& pool, client::RewardClient* client)
      : s_(s), pool_(pool), client_(client) {}

  Outcome Run() {
    const auto begin = Clock::now();
    const auto counted_from = begin + std::chrono::milliseconds(s_.warmup_ms);
    const auto end =
        counted_from + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s_.seconds));
    const auto slot = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / s_.rate));
    for (int64_t k = 0;; ++k) {
      const auto due = begin + slot * k;
      if (due >= end) break;
      if (Clock::now() < due) std::this_thread::sleep_until(due);
      {
        std::unique_lock<std::mutex> lock(mutex_);
        room_.wait(lock, [&] { return in_flight_ < s_.concurrency || stopped_; });
        if (stopped_) break;
        ++in_flight_;
      }
      const auto sent = Clock::now();
      if (sent >= end) {
        std::lock_guard<std::mutex> lock(mutex_);
        --in_flight_;
        break;
      }
      const bool counted = sent >= counted_from;
      if (counted && sent - due > slot) ++late_;
      const Batch& b = pool_[static_cast<size_t>(k) % pool_.size()];
      client_->ScoreAsync(s_.model_name, b.obs, b.act, [self = shared_from_this(), counted](client::ScoreResult r) {
        std::lock_guard<std::mutex> lock(self->mutex_);
        Outcome& o = self->out_;
        if (counted) {
          CountReply(r, &o, &self->samples_);
        }
        // refused input: sending more of it would not help
        if (!r.ok() && r.status != client::ScoreStatus::kDeadlineExceeded) self->stopped_ = true;
        --self->in_flight_;
        self->room_.notify_all();
      });
    }
    std::unique_lock<std::mutex> lock(mutex_);
    room_.wait(lock, [&] { return in_flight_ == 0; });
    out_.seconds = std::chrono::duration<double>(Clock::now() - counted_from).count();
    out_.late = late_;
    out_.samples = SampleMatrix(samples_);
    return out_;
  }

 private:
  const Settings& s_;
  const std::vector<Batch>& pool_;
  client::RewardClient* client_;
  std::mutex mutex_;
  std::condition_variable room_;
  std::vector<Sample> samples_;
  Outcome out_;
  long long in_flight_ = 0;
  int64_t late_ = 0;  // the sender's thread only
  bool stopped_ = false;
};

// everything the command line says
struct Options {
  Settings run;
  std::string obs_path, act_path, label, latencies_out, self, child_report;
  long long processes = 1;
  double rate = 0;  // requests/s in total
  double noise = 0.1;
  uint64_t seed = 1;
  bool json = false;
  long long threads = 0;
  ClientOptions connection;
};

void AddOptions(CLI::App& app, Options* o) {
  Settings& s = o->run;
  app.add_option("--model", s.model_name, "the server's model to load (or --in-process)");
  app.add_option("--in-process", s.model_file, "a model file to score in this process instead");
  app.add_option("--obs", o->obs_path, "observations .npy to draw rows from")->required();
  app.add_option("--act", o->act_path, "actions .npy to draw rows from")->required();
  app.add_option("--batch-rows", s.batch_rows, "rows per request (N)")->capture_default_str();
  app.add_option("--processes", o->processes, "client processes (W, up to 64)")->capture_default_str();
  app.add_option("--concurrency", s.concurrency, "requests in flight per process (C)")->capture_default_str();
  app.add_option("--rate", o->rate, "offered requests/s in total (0: closed loop)")->capture_default_str();
  app.add_option("--seconds", s.seconds, "counted seconds (S)")->capture_default_str();
  app.add_option("--warmup-ms", s.warmup_ms, "uncounted warm-up")->capture_default_str();
  app.add_option("--noise", o->noise, "action noise in column standard deviations")->capture_default_str();
  app.add_option("--seed", o->seed, "seeds the batches")->capture_default_str();
  app.add_option("--label", o->label, "a label for the report");
  app.add_flag("--json", o->json, "print the report as one JSON line");
  app.add_option("--latencies-out", o->latencies_out,
                 "write (latency, queue, compute, reply wait or -1) per request, ms");
  o->self = SiblingProgram("reward_load");
  app.add_option("--self", o->self, "this program, for W > 1")->capture_default_str();
  // internal: where a child process leaves its samples and counters
  app.add_option("--child-report", o->child_report)->group("");
  AddClientOptions(app, &o->connection, 2, std::chrono::milliseconds(30000));
  cli::AddThreadsOption(app, &o->threads);
}

void Validate(const Options& o) {
  const Settings& s = o.run;
  EVB_THROW_UNLESS(s.model_name.empty() != s.model_file.empty(),
                   "give exactly one of --model NAME (through the server) and --in-process MODEL_FILE");
  EVB_THROW_UNLESS(s.batch_rows > 0 && s.batch_rows <= (1 << 20),
                   "--batch-rows must be in [1, 1048576], got " << s.batch_rows);
  EVB_THROW_UNLESS(o.processes > 0 && o.processes <= 64, "--processes must be in [1, 64], got " << o.processes);
  EVB_THROW_UNLESS(s.concurrency > 0 && s.concurrency <= 256,
                   "--concurrency must be in [1, 256], got " << s.concurrency);
  EVB_THROW_UNLESS(o.rate >= 0, "--rate must be >= 0 (0: closed loop), got " << o.rate);
  EVB_THROW_UNLESS(s.seconds > 0, "--seconds must be positive, got " << s.seconds);
  EVB_THROW_UNLESS(s.warmup_ms >= 0, "--warmup-ms must be >= 0");
  EVB_THROW_UNLESS(o.noise >= 0, "--noise must be >= 0, got " << o.noise);
}

// the options a child gets: ours minus what the parent handles, plus its share
std::vector<std::string> ChildArgv(const CLI::App& app, const Options& o, int k, const std::string& report) {
  std::vector<std::string> argv = {o.self};
  const std::vector<std::string> mine =
      cli::ParsedArguments(app, {"--processes", "--rate", "--seed", "--json", "--latencies-out", "--label", "--self",
                            "--client-id"});
  argv.insert(argv.end(), mine.begin(), mine.end());
  argv.insert(argv.end(), {"--processes", "1", "--seed", std::to_string(o.seed + static_cast<uint64_t>(k)),
                           "--child-report", report});
  if (o.rate > 0) argv.insert(argv.end(), {"--rate", cli::FormatNumber(o.rate / static_cast<double>(o.processes))});
  const std::string& client_id = o.connection.config.client_id;
  if (!client_id.empty()) argv.insert(argv.end(), {"--client-id", client_id + "-" + std::to_string(k)});
  return argv;
}

std::string FirstErrorLine(const std::string& log_path) {
  std::ifstream in(log_path);
  std::string line;
  while (std::getline(in, line))
    if (line.find("error") != std::string::npos) return line;
  return "(no error in " + log_path + ")";
}

// W > 1: the children measure side by side; their samples are concatenated, counters summed
Outcome RunChildren(const CLI::App& app, const Options& o) {
  char dir_template[] = "/tmp/reward_load.XXXXXX";
  EVB_THROW_UNLESS(::mkdtemp(dir_template) != nullptr, "cannot make a temporary directory in /tmp");
  const std::string dir = dir_template;
  std::vector<std::unique_ptr<ChildProcess>> children;
  for (int k = 0; k < o.processes; ++k) {
    const std::string report = dir + "/" + std::to_string(k);
    children.push_back(std::make_unique<ChildProcess>(ChildArgv(app, o, k, report), report + ".log"));
  }
  Outcome outcome;
  std::vector<RowMatrix> parts;
  std::string problems;
  for (int k = 0; k < o.processes; ++k) {
    const std::string report = dir + "/" + std::to_string(k);
    const int code = children[static_cast<size_t>(k)]->Wait();
    std::ifstream counters_file(report + ".counters.npy");
    if (!counters_file) {  // it never got to measuring
      problems += "\n  process " + std::to_string(k) + " exited " + std::to_string(code) + ": " +
                  FirstErrorLine(report + ".log");
      continue;
    }
    AddCounters(ReadNpy(report + ".counters.npy"), &outcome);
    parts.push_back(ReadNpy(report + ".samples.npy"));
    if (code != 0 && outcome.first_failure.empty()) outcome.first_failure = FirstErrorLine(report + ".log");
  }
  std::system(("rm -rf '" + dir + "'").c_str());
  EVB_THROW_UNLESS(problems.empty(), "load processes failed to run:" << problems);
  Eigen::Index n = 0;
  for (const auto& p : parts) n += p.rows();
  outcome.samples.resize(n, kSampleColumns);
  n = 0;
  for (const auto& p : parts) {
    if (p.rows() > 0) outcome.samples.middleRows(n, p.rows()) = p;
    n += p.rows();
  }
  return outcome;
}

// the report: the processes ran side by side, each for `seconds` after its warm-up
cli::Json Report(const Options& o, const Outcome& outcome) {
  const Settings& s = o.run;
  const bool in_process = !s.model_file.empty();
  const RowMatrix& samples = outcome.samples;
  const Eigen::Index n = samples.rows();
  const Vector lat = n ? Vector(samples.col(0)) : Vector();
  const Vector queue = n ? Vector(samples.col(1)) : Vector();
  const Vector compute = n ? Vector(samples.col(2)) : Vector();
  const Vector transport = n ? Vector((lat - queue - compute).cwiseMax(0.0)) : Vector();
  // the reply's wait in the client's port, over the replies that have one
  std::vector<double> known_waits;
  for (Eigen::Index i = 0; i < n; ++i)
    if (samples(i, 3) >= 0) known_waits.push_back(samples(i, 3));
  const Vector reply_wait =
      Eigen::Map<const Vector>(known_waits.data(), static_cast<Eigen::Index>(known_waits.size()));
  const auto q = [&](const Vector& v, double p) { return v.size() ? Quantile(v, p) : 0.0; };
  const double elapsed = std::max(outcome.seconds, 1e-9);
  const double achieved = static_cast<double>(n) / elapsed;
  const double offered = o.rate > 0 ? o.rate : achieved;
  cli::Json j;
  if (!o.label.empty()) j["label"] = o.label;
  j["mode"] = in_process ? "in-process" : "server";
  j["model"] = in_process ? s.model_file : s.model_name;
  j["batch_rows"] = s.batch_rows;
  j["processes"] = o.processes;
  j["concurrency"] = s.concurrency;
  j["open_loop"] = o.rate > 0 ? 1 : 0;
  j["seconds"] = elapsed;
  j["offered_requests_per_s"] = offered;
  j["requests_per_s"] = achieved;
  j["offered_rows_per_s"] = offered * static_cast<double>(s.batch_rows);
  j["rows_per_s"] = achieved * static_cast<double>(s.batch_rows);
  j["requests"] = static_cast<long long>(n);
  j["rows"] = static_cast<long long>(n * s.batch_rows);
  j["late"] = outcome.late;
  for (const auto& [name, v] :
       std::vector<std::pair<std::string, const Vector*>>{{"latency", &lat},
                                                          {"queue", &queue},
                                                          {"compute", &compute},
                                                          {"transport", &transport},
                                                          {"reply_wait", &reply_wait}}) {
    j[name + "_p50_ms"] = q(*v, 0.5);
    j[name + "_p90_ms"] = q(*v, 0.9);
    j[name + "_p99_ms"] = q(*v, 0.99);
    j[name + "_max_ms"] = v->size() ? v->maxCoeff() : 0.0;
  }
  j["reply_wait_known"] = static_cast<long long>(known_waits.size());
  j["retries"] = outcome.retries;
  j["overloaded"] = outcome.overloaded;
  j["lost"] = outcome.lost;
  j["failures"] = outcome.failed;
  return j;
}

std::string ReportLine(const Options& o, const cli::Json& j) {
  std::ostringstream line;
  line << std::setprecision(4) << "reward_load" << (o.label.empty() ? "" : " " + o.label) << ": "
       << j["mode"].get<std::string>() << ", " << o.run.batch_rows << " rows, " << o.processes
       << " process(es) x " << o.run.concurrency << " in flight"
       << (o.rate > 0 ? ", offered " + cli::FormatNumber(o.rate) + " requests/s"
                      : std::string(", closed loop"))
       << ": " << j["rows_per_s"].get<double>() << " rows/s, " << j["requests_per_s"].get<double>()
       << " requests/s; latency p50 " << j["latency_p50_ms"].get<double>() << " ms, p90 "
       << j["latency_p90_ms"].get<double>() << " ms, p99 " << j["latency_p99_ms"].get<double>()
       << " ms (p50 queue " << j["queue_p50_ms"].get<double>() << ", compute "
       << j["compute_p50_ms"].get<double>() << ", transport " << j["transport_p50_ms"].get<double>() << " ms";
  if (j["reply_wait_known"].get<long long>() > 0)
    line << "; reply wait in the client's port p99 " << j["reply_wait_p99_ms"].get<double>() << " ms";
  line << "); retries " << j["retries"].get<int64_t>() << ", overloaded " << j["overloaded"].get<int64_t>()
       << ", lost " << j["lost"].get<int64_t>() << ", failures " << j["failures"].get<int64_t>() << "\n";
  return line.str();
}

}  // namespace

int RunRewardLoad(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  CLI::App app(kAbout, "reward_load");
  Options o;
  AddOptions(app, &o);
  return cli::RunTool(app, argc, argv, out, err, [&] {
    Validate(o);
    // each thread has its request in flight unless told otherwise
    if (app.count("--max-in-flight") == 0) o.connection.config.max_in_flight = static_cast<int>(o.run.concurrency);
    const client::ClientConfig config = o.connection.Config();
    const auto thread_limit = cli::LimitThreads(o.threads);

    // the rows to draw batches from, and the model when scoring in this process
    const RowMatrix obs = ReadNpy(o.obs_path), act = ReadNpy(o.act_path);
    EVB_THROW_UNLESS(obs.rows() == act.rows() && obs.rows() > 0,
                     o.obs_path << " and " << o.act_path << " must have the same, non-zero, number of rows");
    std::unique_ptr<RewardModel> model;
    if (!o.run.model_file.empty()) {
      model = std::make_unique<RewardModel>(LoadModel(o.run.model_file));
      EVB_THROW_UNLESS(model->info().obs_dim == obs.cols() && model->info().act_dim == act.cols(),
                       o.run.model_file << " takes obs_dim " << model->info().obs_dim << " and act_dim "
                                        << model->info().act_dim << ", the rows have " << obs.cols()
                                        << " and " << act.cols());
    }

    // measure: in this process, or in W children
    Outcome outcome;
    if (o.processes == 1) {
      Settings s = o.run;
      s.rate = o.rate;
      const std::vector<Batch> pool = MakeBatches(obs, act, static_cast<int>(s.batch_rows), o.noise, o.seed);
      std::unique_ptr<client::RewardClient> client;
      if (!model) client = std::make_unique<client::RewardClient>(config);
      // through the server: one thread of chained requests (closed loop) or one paced sender
      // (open loop); in this process C threads
      if (client && s.rate <= 0) {
        outcome = std::make_shared<Chain>(s, pool, client.get())->Run();
      } else if (client) {
        outcome = std::make_shared<Paced>(s, pool, client.get())->Run();
      } else {
        outcome = RunThreads(s, pool, model.get(), client.get());
      }
      if (!o.child_report.empty()) {  // a child: the parent merges, and prints
        WriteNpy(o.child_report + ".samples.npy", outcome.samples);
        WriteNpy(o.child_report + ".counters.npy", CountersRow(outcome));
        if (!outcome.first_failure.empty())
          err << "reward_load: error: first failure: " << outcome.first_failure << "\n";
        return outcome.lost + outcome.failed > 0 ? 3 : 0;
      }
    } else {
      outcome = RunChildren(app, o);
    }

    // report
    if (!o.latencies_out.empty()) WriteNpy(o.latencies_out, outcome.samples);
    const cli::Json report = Report(o, outcome);
    out << (o.json ? cli::JsonLine(report) + "\n" : ReportLine(o, report));
    if (outcome.lost + outcome.failed > 0) {
      err << "reward_load: " << outcome.lost << " requests lost, " << outcome.failed
          << " failed; first: " << outcome.first_failure << "\n";
      return 3;
    }
    return 0;
  });
}

}  // namespace evb::tools

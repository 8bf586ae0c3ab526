// reward_load: a load client that sends expert-like rows to reward_server (or scores them in
// process, for comparison) for a fixed time and reports rows/s and latency percentiles.
#include <atomic>
#include <chrono>
#include <iomanip>
#include <memory>
#include <mutex>
#include <random>
#include <thread>

#include "client/reward_client.h"
#include "core/check.h"
#include "core/metrics.h"
#include "core/model.h"
#include "io/model_file.h"
#include "io/npy.h"
#include "tools/client_commands.h"
#include "tools/client_options.h"

namespace evb::tools {

namespace {
constexpr const char* kUsage =
    "usage: reward_load (--model NAME | --in-process MODEL_FILE) --obs O.npy --act A.npy\n"
    "                   [--batch-rows N] [--concurrency C] [--seconds S] [--warmup-ms MS] [--noise X]\n"
    "                   [--seed S] [--label L] [--json] [--latencies-out L.npy]\n"
    "C caller threads each score batches of N rows in a closed loop for S seconds (after a warm-up\n"
    "that is not counted): windows of the given rows with Gaussian noise of X column standard\n"
    "deviations added to the actions. --in-process scores the same batches with the model file in\n"
    "this process (what reward_score does) instead of through the server. --latencies-out writes\n"
    "every counted request's (latency, server queue, server compute) in ms, for merging runs.\n";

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

struct Sample {
  double latency_us, queue_us, compute_us;
};
}  // namespace

int RunRewardLoad(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  return RunTool(
      "reward_load", std::string(kUsage) + kClientOptionsUsage, argc, argv, out, err, [&](Args& args) {
        const std::string model_name = args.TakeString("model", "");
        const std::string model_file = args.TakeString("in-process", "");
        EVB_THROW_UNLESS(model_name.empty() != model_file.empty(),
                         "give exactly one of --model NAME (through the server) and --in-process MODEL_FILE");
        const std::string obs_path = args.TakeRequired("obs", "observations .npy to draw rows from");
        const std::string act_path = args.TakeRequired("act", "actions .npy to draw rows from");
        const long long batch_rows = args.TakeInt("batch-rows", 1000);
        const long long concurrency = args.TakeInt("concurrency", 2);
        const double seconds = args.TakeDouble("seconds", 5.0);
        const long long warmup_ms = args.TakeInt("warmup-ms", 500);
        const double noise = args.TakeDouble("noise", 0.1);
        const auto seed = static_cast<uint64_t>(args.TakeInt("seed", 1));
        const std::string label = args.TakeString("label", "");
    const std::string latencies_out = args.TakeString("latencies-out", "");
        const bool json = args.TakeFlag("json");
        const client::ClientConfig config = TakeClientOptions(
            args, static_cast<int>(std::max(1LL, concurrency)), std::chrono::milliseconds(30000));
        const auto thread_limit = args.TakeThreadLimit();
        args.RejectRest("reward_load");
        EVB_THROW_UNLESS(batch_rows > 0 && batch_rows <= (1 << 20),
                         "--batch-rows must be in [1, 1048576], got " << batch_rows);
        EVB_THROW_UNLESS(concurrency > 0 && concurrency <= 256,
                         "--concurrency must be in [1, 256], got " << concurrency);
        EVB_THROW_UNLESS(seconds > 0, "--seconds must be positive, got " << seconds);
        EVB_THROW_UNLESS(warmup_ms >= 0, "--warmup-ms must be >= 0");
        EVB_THROW_UNLESS(noise >= 0, "--noise must be >= 0, got " << noise);

        const RowMatrix obs = ReadNpy(obs_path), act = ReadNpy(act_path);
        EVB_THROW_UNLESS(obs.rows() == act.rows() && obs.rows() > 0,
                         obs_path << " and " << act_path << " must have the same, non-zero, number of rows");
        const std::vector<Batch> pool = MakeBatches(obs, act, static_cast<int>(batch_rows), noise, seed);
        std::unique_ptr<RewardModel> model;
        std::unique_ptr<client::RewardClient> client;
        if (!model_file.empty()) {
          model = std::make_unique<RewardModel>(LoadModel(model_file));
          EVB_THROW_UNLESS(model->info().obs_dim == obs.cols() && model->info().act_dim == act.cols(),
                           model_file << " takes obs_dim " << model->info().obs_dim << " and act_dim "
                                      << model->info().act_dim << ", the rows have " << obs.cols() << " and "
                                      << act.cols());
        } else {
          client = std::make_unique<client::RewardClient>(config);
        }

        // closed loop: each thread keeps one batch in flight
        using Clock = std::chrono::steady_clock;
        const auto begin = Clock::now();
        const auto counted_from = begin + std::chrono::milliseconds(warmup_ms);
        const auto end = counted_from +
                         std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
        std::mutex mutex;
        std::vector<Sample> samples;
        std::atomic<int64_t> failures{0}, retries{0}, overloaded{0};
        std::string first_failure;
        std::vector<std::thread> threads;
        for (long long t = 0; t < concurrency; ++t) {
          threads.emplace_back([&, t] {
            for (size_t k = static_cast<size_t>(t);; ++k) {
              const auto sent = Clock::now();
              if (sent >= end) return;
              const Batch& b = pool[k % pool.size()];
              Sample s{0, 0, 0};
              if (model) {
                Vector omega, reward;
                model->Score(b.rows, &omega, &reward);
                s.latency_us = std::chrono::duration<double, std::micro>(Clock::now() - sent).count();
                s.compute_us = s.latency_us;
              } else {
                const client::ScoreResult r = client->Score(model_name, b.obs, b.act);
                if (!r.ok()) {
                  std::lock_guard<std::mutex> lock(mutex);
                  if (failures++ == 0)
                    first_failure = std::string(client::ScoreStatusName(r.status)) + ": " + r.error;
                  if (r.status != client::ScoreStatus::kDeadlineExceeded) return;  // refused input: stop
                  continue;
                }
                retries += r.attempts - 1;
                overloaded += r.overloaded_replies;
                s = Sample{r.latency_us, static_cast<double>(r.queue_us), static_cast<double>(r.compute_us)};
              }
              if (sent >= counted_from) {
                std::lock_guard<std::mutex> lock(mutex);
                samples.push_back(s);
              }
            }
          });
        }
        for (auto& t : threads) t.join();
        const double elapsed = std::chrono::duration<double>(Clock::now() - counted_from).count();

        // report
        const auto n = static_cast<Eigen::Index>(samples.size());
        Vector lat(n), queue(n), compute(n);
        for (Eigen::Index i = 0; i < n; ++i) {
          lat[i] = samples[static_cast<size_t>(i)].latency_us * 1e-3;
          queue[i] = samples[static_cast<size_t>(i)].queue_us * 1e-3;
          compute[i] = samples[static_cast<size_t>(i)].compute_us * 1e-3;
        }
        if (!latencies_out.empty()) {
      RowMatrix raw(n, 3);
      raw.col(0) = lat;
      raw.col(1) = queue;
      raw.col(2) = compute;
      WriteNpy(latencies_out, raw);
    }
    const auto q = [&](const Vector& v, double p) { return v.size() ? Quantile(v, p) : 0.0; };
        const double rows_per_s = static_cast<double>(n) * static_cast<double>(batch_rows) / elapsed;
        JsonObject o;
        if (!label.empty()) o.Add("label", label);
        o.Add("mode", model ? "in-process" : "server").Add("model", model ? model_file : model_name);
        o.Add("batch_rows", batch_rows).Add("concurrency", concurrency).Add("seconds", elapsed);
        o.Add("requests", static_cast<long long>(n)).Add("rows", static_cast<long long>(n * batch_rows));
        o.Add("rows_per_s", rows_per_s).Add("requests_per_s", static_cast<double>(n) / elapsed);
        o.Add("latency_p50_ms", q(lat, 0.5))
            .Add("latency_p90_ms", q(lat, 0.9))
            .Add("latency_p99_ms", q(lat, 0.99));
        o.Add("latency_max_ms", n ? lat.maxCoeff() : 0.0);
        o.Add("queue_p50_ms", q(queue, 0.5)).Add("compute_p50_ms", q(compute, 0.5));
        o.Add("retries", static_cast<long long>(retries))
            .Add("overloaded", static_cast<long long>(overloaded));
        o.Add("failures", static_cast<long long>(failures.load()));
        if (json) {
          out << o.str() << "\n";
        } else {
          out << std::setprecision(4) << "reward_load" << (label.empty() ? "" : " " + label) << ": "
              << (model ? "in-process" : "server") << ", " << batch_rows << " rows x " << concurrency
              << " in flight: " << rows_per_s << " rows/s, " << static_cast<double>(n) / elapsed
              << " requests/s; latency p50 " << q(lat, 0.5) << " ms, p90 " << q(lat, 0.9) << " ms, p99 "
              << q(lat, 0.99) << " ms; retries " << retries.load() << ", overloaded " << overloaded.load()
              << ", failures " << failures.load() << "\n";
        }
        if (failures > 0) {
          err << "reward_load: " << failures.load() << " requests failed; first: " << first_failure << "\n";
          return 3;
        }
        return 0;
      });
}

}  // namespace evb::tools

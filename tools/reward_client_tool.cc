// reward_client: score .npy files through a running reward_server; writes what reward_score
// writes, (rows, 2) = [Omega, reward], or nothing at all.
#include <chrono>
#include <future>
#include <iomanip>

#include "client/sharded_client.h"
#include "core/base/check.h"
#include "core/model.h"
#include "core/io/npy.h"
#include "tools/client_commands.h"
#include "client/client_options.h"

namespace evb::tools {

namespace {
constexpr const char* kAbout =
    "reward_client: scores .npy files through a running reward_server; writes a float64 array (rows, 2): column 0 Omega, column 1 the reward, as reward_score does;\n"
    "every batch must be answered within --deadline-ms (default 60000, enough to ride out a server\n"
    "restart) or nothing is written. With --shards, the request goes to the server of NAME's shard\n"
    "(deploy/README.md, \"Sharding\"; --shard-by model is the default). Exit 0 ok, 2 input refused,\n"
    "3 server not reached in time.";
}  // namespace

int RunRewardClient(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  CLI::App app(kAbout, "reward_client");
  std::string model, obs_path, act_path, out_path, shard_urls, shard_by = "model";
  long long batch_rows = 4096;
  bool quiet = false;
  ClientOptions connection;
  app.add_option("--model", model, "the name the server holds the model under")->required();
  app.add_option("--obs", obs_path, "observations .npy")->required();
  app.add_option("--act", act_path, "actions .npy")->required();
  app.add_option("--out", out_path, "where to write the (rows, 2) .npy")->required();
  app.add_option("--batch-rows", batch_rows, "rows per request")->capture_default_str();
  app.add_flag("--quiet", quiet, "no progress or summary on stderr");
  app.add_option("--shards", shard_urls,
                 "the servers, comma-separated, each REQUEST_URL or REQUEST_URL|REPLY_URL: NAME's shard answers");
  app.add_option("--shard-by", shard_by, "model or client")->capture_default_str();
  AddClientOptions(app, &connection, 4, std::chrono::milliseconds(60000));
  return cli::RunTool(
      app, argc, argv, out, err, [&] {
        EVB_THROW_UNLESS(batch_rows > 0 && batch_rows <= (1 << 24),
                         "--batch-rows must be in [1, 16777216], got " << batch_rows);
        const client::ClientConfig config = connection.Config();

        const RowMatrix obs = ReadNpy(obs_path);
        const RowMatrix act = ReadNpy(act_path);
        EVB_THROW_UNLESS(obs.rows() == act.rows(), obs_path << " has " << obs.rows() << " rows but "
                                                            << act_path << " has " << act.rows());
        RequireFinite(obs, obs_path);
        RequireFinite(act, act_path);
        const client::ModelClient model_client(model, shard_urls, shard_by, config);
        if (model_client.shards() > 0 && !quiet)
          err << "reward_client: model " << model << " -> shard " << model_client.url() << "\n";
        client::RewardClient& client = model_client.get();

        // every batch in flight up to the client's bound; results gathered in order
        const auto start = std::chrono::steady_clock::now();
        std::vector<std::future<client::ScoreResult>> futures;
        std::vector<std::pair<Eigen::Index, Eigen::Index>> spans;
        for (Eigen::Index first = 0; first < obs.rows(); first += batch_rows) {
          const Eigen::Index n = std::min<Eigen::Index>(batch_rows, obs.rows() - first);
          spans.emplace_back(first, n);
          futures.push_back(client.ScoreAsync(model, obs.middleRows(first, n), act.middleRows(first, n)));
        }
        RowMatrix result(obs.rows(), 2);
        int attempts = 0, overloaded = 0;
        auto last_report = start;
        for (size_t k = 0; k < futures.size(); ++k) {
          const client::ScoreResult r = futures[k].get();
          if (!r.ok()) {
            // nothing is written: a partial result must never look like a whole one
            err << "reward_client: error: batch " << k + 1 << " of " << futures.size() << " (rows "
                << spans[k].first << ".." << spans[k].first + spans[k].second - 1
                << "): " << client::ScoreStatusName(r.status) << ": " << r.error << "; nothing written\n";
            if (r.status == client::ScoreStatus::kDeadlineExceeded && client.stats().auth_rejected > 0)
              err << "reward_client: " << client.stats().auth_rejected
                  << " replies were refused by authentication: does the server use the same "
                     "--auth-key-file?\n";
            else if (r.status == client::ScoreStatus::kDeadlineExceeded && client.stats().replies == 0)
              err << "reward_client: no reply at all from " << client.config().reply_lcm_url
                  << ": is reward_server running with --lcm-url " << client.config().lcm_url << "?"
                  << (client.config().auth_key ? " Does it use the same --auth-key-file?" : "")
                  << " (reward_status --lcm-url URL checks)\n";
            return ExitCodeFor(r.status);
          }
          result.block(spans[k].first, 0, spans[k].second, 1) = r.omega;
          result.block(spans[k].first, 1, spans[k].second, 1) = r.reward;
          attempts += r.attempts;
          overloaded += r.overloaded_replies;
          const auto now = std::chrono::steady_clock::now();
          if (!quiet && now - last_report > std::chrono::seconds(2)) {
            err << "reward_client: " << spans[k].first + spans[k].second << " / " << obs.rows() << " rows\n";
            last_report = now;
          }
        }
        const double seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        WriteNpy(out_path, result);
        if (!quiet) {
          const client::ClientStats s = client.stats();
          err << "reward_client: " << obs.rows() << " rows in " << futures.size() << " batches, "
              << std::setprecision(3) << seconds * 1e3 << " ms (" << std::setprecision(4)
              << (seconds > 0 ? obs.rows() / seconds : 0.0) << " rows/s); "
              << attempts - static_cast<int>(futures.size()) << " retries, " << overloaded
              << " overloaded answers, " << s.stale_replies << " stale replies discarded"
              << (s.auth_rejected > 0
                      ? ", " + std::to_string(s.auth_rejected) + " replies refused by authentication"
                      : "")
              << "; wrote " << out_path << "\n";
        }
        return 0;
      });
}

}  // namespace evb::tools

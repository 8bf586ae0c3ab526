// Writes the seed corpus of the fuzz harnesses (committed in tests/fuzz/corpus/):
//   build/tests/fuzz/make_seed_corpus tests/fuzz/corpus
#include <fstream>
#include <string>

#include "core/fit.h"
#include "core/model_file.h"
#include "tests/support/expert_data.h"
#include "evblcm/reward_reply.hpp"
#include "evblcm/server_status.hpp"
#include "tests/support/requests.h"
int main(int argc, char** argv) {
  if (argc != 2) return 2;
  const std::string dir = std::string(argv[1]) + "/";
  const auto e = evb::testing_support::LoadExpert("Hopper", 1000);
  auto write = [&](const std::string& path, const std::vector<uint8_t>& b) {
    std::ofstream(path, std::ios::binary)
        .write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
  };

  for (int rows : {0, 1, 3, 17}) {
    auto r = evb::testing_support::MakeRequest(e.obs, e.act, 5, "fuzzer", "hopper", 10, rows);
    std::vector<uint8_t> b(static_cast<size_t>(r.getEncodedSize()));
    r.encode(b.data(), 0, static_cast<int>(b.size()));
    write(dir + "request/valid_" + std::to_string(rows) + "_rows", b);
  }
  for (int rows : {3, 17}) {  // version 5's float32 rows
    const auto r = evb::testing_support::WithFloat32Rows(
        evb::testing_support::MakeRequest(e.obs, e.act, 7, "fuzzer", "hopper", 20, rows));
    std::vector<uint8_t> b(static_cast<size_t>(r.getEncodedSize()));
    r.encode(b.data(), 0, static_cast<int>(b.size()));
    write(dir + "request/f32_valid_" + std::to_string(rows) + "_rows", b);
  }
  auto r = evb::testing_support::MakeRequest(e.obs, e.act, 6, "fuzzer", "walker", 0, 2);
  std::vector<uint8_t> b(static_cast<size_t>(r.getEncodedSize()));
  r.encode(b.data(), 0, static_cast<int>(b.size()));
  write(dir + "request/unknown_model", b);
  // a reply and a status: the harness runs every decoder on every input
  evblcm::reward_reply reply{};
  reply.request_id = 5;
  reply.client_id = "fuzzer";
  reply.rows = 2;
  reply.omega = {0.5, 1.5};
  reply.reward = {0.9, 0.7};
  std::vector<uint8_t> rb(static_cast<size_t>(reply.getEncodedSize()));
  reply.encode(rb.data(), 0, static_cast<int>(rb.size()));
  write(dir + "request/reply_2_rows", rb);
  evblcm::server_status status{};
  status.server_id = "host:1";
  status.num_models = 1;
  status.models.resize(1);
  status.models[0].name = "hopper";
  status.models[0].estimator = "evb";
  std::vector<uint8_t> sb(static_cast<size_t>(status.getEncodedSize()));
  status.encode(sb.data(), 0, static_cast<int>(sb.size()));
  write(dir + "request/status_1_model", sb);
  evb::FitConfig fit;
  fit.traj_len = 500;
  fit.options.Set("features", "8");
  const auto small = evb::FitRewardModel(e.obs.topRows(1000), e.act.topRows(1000), fit).Serialize();
  write(dir + "model_file/evb_8_features", small);
  evb::FitConfig kde;
  kde.estimator = "kde";
  kde.traj_len = 100;
  const auto km = evb::FitRewardModel(e.obs.topRows(200), e.act.topRows(200), kde).Serialize();
  write(dir + "model_file/kde_200_rows", km);
  return 0;
}

// Fuzz harness: every byte string the server's request path can receive. Decode (layout walk
// first), validate against a loaded model, and score what is admitted; also the client's reply
// decode and the status decode. Nothing may crash, hang, or allocate what a length field claims
// without the bytes to back it.
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <memory>
#include <string>

#include "core/base/check.h"
#include "core/fit.h"
#include "evblcm/reward_reply.hpp"
#include "core/model_file.h"
#include "protocol/decoders.h"
#include "server/model_store.h"
#include "server/request_handler.h"
#include "tests/fuzz/fuzz_target.h"

namespace {

// a small model on a fixed synthetic data set (11 + 3 columns like Hopper), loaded once
const evb::server::ModelStore& Store() {
  static const auto* store = [] {
    evb::RowMatrix rows(400, 14);
    for (Eigen::Index i = 0; i < rows.rows(); ++i)
      for (Eigen::Index j = 0; j < rows.cols(); ++j)
        rows(i, j) = std::sin(0.37 * static_cast<double>(i) + 1.3 * static_cast<double>(j));
    evb::EstimatorOptions options;
    options.Set("features", "16");
    // through a file, as the server loads its models
    const std::string path = std::filesystem::temp_directory_path() /
                             ("evb_request_fuzz_" + std::to_string(::getpid()) + ".model");
    evb::SaveModel(path, evb::FitSupportOnly(rows, 11, "evb", options, 1));
    auto* s = new evb::server::ModelStore();
    s->Load("hopper", path);
    std::filesystem::remove(path);
    return s;
  }();
  return *store;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  evb::server::RequestLimits limits;
  limits.max_rows = 4096;
  limits.max_bytes = 1 << 20;
  std::string error;
  auto request = evb::protocol::DecodeRequest(data, static_cast<int64_t>(size), limits.max_bytes, &error);
  if (request) {
    const auto v = evb::server::ValidateRequest(*request, Store(), limits);
    if (v.status == evblcm::reward_reply::STATUS_OK) {
      const auto reply = evb::server::ScoreRequest(*request, *v.model);
      EVB_DEMAND(reply.rows == request->rows);
    } else {
      EVB_DEMAND(!v.error.empty());
    }
  } else {
    EVB_DEMAND(!error.empty());
  }
  // the client's reply decoder and reward_status's status decoder
  error.clear();
  if (auto reply = evb::protocol::DecodeReply(data, static_cast<int64_t>(size), &error))
    EVB_DEMAND(reply->omega.size() == static_cast<size_t>(reply->rows) &&
               reply->reward.size() == reply->omega.size());
  else
    EVB_DEMAND(!error.empty());
  error.clear();
  if (auto status = evb::protocol::DecodeStatus(data, static_cast<int64_t>(size), &error))
    EVB_DEMAND(status->models.size() == static_cast<size_t>(status->num_models));
  else
    EVB_DEMAND(!error.empty());
  return 0;
}

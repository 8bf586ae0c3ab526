#pragma once

#include <string>

#include "core/fit.h"
#include "core/base/types.h"
#include "core/model_file.h"
#include "core/io/npy.h"

namespace evb::testing_support {

/// The first `rows` rows of a bundled environment's demonstrations ("Hopper", "Walker2d", ...).
struct ExpertRows {
  RowMatrix obs, act;
};

inline ExpertRows LoadExpert(const std::string& env, int rows) {
  const std::string dir = EVB_DATA_DIR;
  return {ReadNpy(dir + "/" + env + "-v2.observations.npy").topRows(rows),
          ReadNpy(dir + "/" + env + "-v2.actions.npy").topRows(rows)};
}

/// Fits a small default EVB model (64 rff features, trajectories of 500 rows) and saves it.
inline void SaveSmallEvbModel(const ExpertRows& e, const std::string& path) {
  FitConfig config;
  config.traj_len = 500;
  config.options.Set("features", "64");
  SaveModel(path, FitRewardModel(e.obs, e.act, config));
}

}  // namespace evb::testing_support

#pragma once

#include <string>

#include "core/model.h"

namespace evb {

/// Writes the model file atomically (whole or not at all).
void SaveModel(const std::string& path, const RewardModel& model);

/// Reads a model file; throws InputError naming the file and the problem (unreadable, not a
/// model file, wrong version, truncated, corrupted).
RewardModel LoadModel(const std::string& path);

}  // namespace evb

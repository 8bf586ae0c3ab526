#pragma once

// Transitional: the random source is core/base/random.h; this header goes once nothing includes it.
#include "core/base/random.h"

namespace evb::rl {
using evb::RandomPermutation;
using evb::Rng;
using evb::RngFromState;
using evb::RngState;
using evb::StandardNormal;
using evb::Uniform01;
}  // namespace evb::rl

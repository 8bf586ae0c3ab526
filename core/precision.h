#pragma once

#include <string>

#include "core/base/types.h"

namespace evb {

/// The arithmetic a fitted estimator scores in, chosen per model at fit time (`--precision`) and
/// stored in the model file. Fitting (Gram matrices, factorisations, trees) is always float64;
/// float32 changes only the scoring kernels, whose products then run at twice the SIMD width.
enum class Precision {
  kFloat64,
  kFloat32,
};

/// Parses "float64" or "float32"; throws InputError naming the value otherwise.
Precision ParsePrecision(const std::string& name);
std::string PrecisionName(Precision precision);

}  // namespace evb

#include "core/precision.h"

#include "core/base/check.h"

namespace evb {

Precision ParsePrecision(const std::string& name) {
  if (name == "float64") return Precision::kFloat64;
  if (name == "float32") return Precision::kFloat32;
  throw InputError("--precision " + name + " is not one of: float32 float64");
}

std::string PrecisionName(Precision precision) {
  return precision == Precision::kFloat32 ? "float32" : "float64";
}

}  // namespace evb

#include "core/registry.h"

#include <sstream>

#include "core/base/check.h"

namespace evb {

namespace {
using Factory = std::unique_ptr<SupportEstimator> (*)(const EstimatorOptions&);
struct Entry {
  const char* kind;
  Factory make;
};
// the one registry: adding an estimator adds a line here and a file pair in estimators/
constexpr Entry kEntries[] = {
    {"evb", &MakeSieve}, {"ij", &MakeIjForest}, {"ntk", &MakeNtk},
    {"kde", &MakeKde},   {"red", &MakeRed},
};

Factory Find(const std::string& kind) {
  for (const auto& e : kEntries)
    if (kind == e.kind) return e.make;
  std::ostringstream known;
  for (const auto& e : kEntries) known << " " << e.kind;
  throw InputError("unknown estimator '" + kind + "'; known estimators:" + known.str());
}
}  // namespace

const std::vector<std::string>& EstimatorKinds() {
  static const std::vector<std::string> kinds = [] {
    std::vector<std::string> k;
    for (const auto& e : kEntries) k.emplace_back(e.kind);
    return k;
  }();
  return kinds;
}

std::unique_ptr<SupportEstimator> MakeEstimator(const std::string& kind,
                                                const EstimatorOptions& options) {
  auto estimator = Find(kind)(options);
  // --precision belongs to every estimator: float32 where its kernels exist (core/precision.h)
  const std::string precision =
      options.GetChoice("precision", PrecisionName(estimator->default_precision()), {"float32", "float64"});
  estimator->set_precision(ParsePrecision(precision));
  options.RejectUnused(kind);
  return estimator;
}

std::unique_ptr<SupportEstimator> MakeEmptyEstimator(const std::string& kind) {
  return Find(kind)(EstimatorOptions{});
}

}  // namespace evb

#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/estimator.h"

namespace evb {

/// Estimator kinds known to the registry, in the order the docs list them.
const std::vector<std::string>& EstimatorKinds();

/// Makes an unfitted estimator of the given kind from its options. Throws InputError for an
/// unknown kind, an unknown option or a bad option value.
std::unique_ptr<SupportEstimator> MakeEstimator(const std::string& kind,
                                                const EstimatorOptions& options);

/// Makes an empty estimator of the given kind, to be filled by Load (model files).
std::unique_ptr<SupportEstimator> MakeEmptyEstimator(const std::string& kind);

// Factories, one per estimator file in core/estimators/.
std::unique_ptr<SupportEstimator> MakeSieve(const EstimatorOptions& options);
std::unique_ptr<SupportEstimator> MakeIjForest(const EstimatorOptions& options);
std::unique_ptr<SupportEstimator> MakeNtk(const EstimatorOptions& options);
std::unique_ptr<SupportEstimator> MakeKde(const EstimatorOptions& options);
std::unique_ptr<SupportEstimator> MakeRed(const EstimatorOptions& options);

}  // namespace evb

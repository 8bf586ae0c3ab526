#pragma once

#include <string>

#include "core/estimator.h"
#include "core/fit.h"
#include "tools/cli/flags.h"
#include "tools/cli/json.h"

namespace evb::tools {

/// Adds the tau options reward_fit and imitate share to app, filling *config when parsed:
/// --tau X (TauRule::kFixed, X > 0) or --calibrate (TauRule::kCalibrate), which exclude each
/// other, and --calibration-q Q / --calibration-r R (the quantile and its reward). Neither: the
/// estimator's default rule. *config must outlive the parse; its tau_rule starts at kDefault.
void AddTauOptions(CLI::App& app, FitConfig* config);

/// Lets app pass unknown `--key value` pairs on as estimator options (CLI11's extras), with
/// their list in the help's footer. The options are checked by MakeEstimator, which names any the
/// estimator does not know.
void AllowEstimatorOptions(CLI::App& app);
/// The estimator options app was given (after parsing; see ExtraOptions).
EstimatorOptions EstimatorOptionsOf(const CLI::App& app);

/// An estimator's parameters as a JSON object, and as "key=value key=value" for summaries.
cli::Json DescriptionJson(const Description& description);
std::string FormatDescription(const Description& description);

}  // namespace evb::tools

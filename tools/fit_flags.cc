#include "tools/fit_flags.h"

#include <cmath>
#include <sstream>

#include "core/base/check.h"

namespace evb::tools {

namespace {
constexpr const char* kEstimatorOptionsHelp =
    "Estimator options (any other --key value is handed to the estimator; defaults in\n"
    "docs/estimators.md):\n"
    "  evb: --basis {linear,poly2,rff,relu,paper-linear} --features L --lambda X --lengthscale L --alpha A\n"
    "  ij:  --trees B --min-leaf M --max-features F --max-depth D --signal S --variance V\n"
    "  ntk: --depth D --lambda X --inducing M --bias B\n"
    "  kde: --pca K --pca-variance F --whiten --bandwidth {H,scott,silverman,cv} --kde-method M --tol T\n"
    "       --cv-block N\n"
    "  red: --hidden H --target-width W --target-layers L --outputs O --ensemble K --epochs E --batch B\n"
    "       --lr X --predictor-layers L --raw\n";

void SetRule(FitConfig* config, TauRule rule) {
  EVB_THROW_UNLESS(config->tau_rule == TauRule::kDefault, "--tau and --calibrate exclude each other");
  config->tau_rule = rule;
}
}  // namespace

void AddTauOptions(CLI::App& app, FitConfig* config) {
  app.add_option_function<double>(
         "--tau",
         [config](double tau) {
           EVB_THROW_UNLESS(tau > 0 && std::isfinite(tau), "--tau must be positive, got " << tau);
           SetRule(config, TauRule::kFixed);
           config->tau = tau;
         },
         "a fixed tau: reward = exp(-tau * Omega)")
      ->type_name("X");
  app.add_flag_callback(
      "--calibrate", [config] { SetRule(config, TauRule::kCalibrate); },
      "calibrate tau on held-out trajectories (excludes --tau)");
  app.add_option("--calibration-q", config->calibration_q,
                 "calibration: the q-quantile of held-out expert Omega ...")
      ->capture_default_str();
  app.add_option("--calibration-r", config->calibration_r, "... gets reward r")->capture_default_str();
}

void AllowEstimatorOptions(CLI::App& app) {
  app.allow_extras();
  app.footer(kEstimatorOptionsHelp);
}

EstimatorOptions EstimatorOptionsOf(const CLI::App& app) {
  EstimatorOptions options;
  for (const auto& [key, value] : cli::ExtraOptions(app)) options.Set(key, value);
  return options;
}

cli::Json DescriptionJson(const Description& description) {
  cli::Json j = cli::Json::object();
  for (const auto& [key, value] : description) std::visit([&, &k = key](const auto& v) { j[k] = v; }, value);
  return j;
}

std::string FormatDescription(const Description& description) {
  std::ostringstream out;
  bool first = true;
  for (const auto& [key, value] : description) {
    out << (first ? "" : " ") << key << "=";
    first = false;
    if (const auto* d = std::get_if<double>(&value))
      out << cli::FormatNumber(*d);
    else
      std::visit([&](const auto& v) { out << v; }, value);
  }
  return out.str();
}

}  // namespace evb::tools

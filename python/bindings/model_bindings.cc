// fit, load and Model: reward_fit's and reward_score's work from Python, on the same C++ code.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <cmath>
#include <memory>
#include <string>

#include "core/base/check.h"
#include "core/fit.h"
#include "core/model.h"
#include "core/model_file.h"
#include "core/registry.h"
#include "python/bindings/arrays.h"
#include "python/bindings/bindings.h"
#include "tools/cli/flags.h"

namespace py = pybind11;

namespace evb::python {

namespace {
using ModelPtr = std::shared_ptr<RewardModel>;

// a keyword argument as reward_fit's `--key value`: min_leaf -> min-leaf, lambda_ -> lambda;
// True is a bare flag (--whiten), False leaves the option out
void AddOption(EstimatorOptions* options, std::string key, const py::handle& value) {
  if (!key.empty() && key.back() == '_') key.pop_back();
  for (char& c : key)
    if (c == '_') c = '-';
  if (py::isinstance<py::bool_>(value)) {
    if (value.cast<bool>()) options->Set(key, "");
    return;
  }
  EVB_THROW_UNLESS(py::isinstance<py::str>(value) || py::isinstance<py::int_>(value) ||
                       py::isinstance<py::float_>(value),
                   "option " << key << ": expected a number, a string or a bool, got "
                             << py::str(py::type::of(value)).cast<std::string>());
  // repr of a float is its shortest round-trip text, so the C++ side parses the same double
  options->Set(key, py::str(value).cast<std::string>());
}

void SetTau(FitConfig* config, const py::object& tau) {
  if (tau.is_none()) return;  // the estimator's default rule
  if (py::isinstance<py::str>(tau)) {
    const std::string rule = tau.cast<std::string>();
    EVB_THROW_UNLESS(rule == "calibrate", "tau must be a positive number, None or \"calibrate\", got \"" << rule
                                                                                                   << "\"");
    config->tau_rule = TauRule::kCalibrate;
    return;
  }
  EVB_THROW_UNLESS(!py::isinstance<py::bool_>(tau) && (py::isinstance<py::float_>(tau) || py::isinstance<py::int_>(tau)),
                   "tau must be a positive number, None or \"calibrate\"");
  const double value = tau.cast<double>();
  EVB_THROW_UNLESS(value > 0 && std::isfinite(value), "--tau must be positive, got " << value);
  config->tau_rule = TauRule::kFixed;
  config->tau = value;
}

py::object DescValueToPython(const DescValue& value) {
  return std::visit([](const auto& v) -> py::object { return py::cast(v); }, value);
}

// the facts reward_fit --json prints, under the same keys
py::dict InfoDict(const RewardModel& model) {
  const ModelInfo& info = model.info();
  py::dict d;
  d["estimator"] = model.estimator().kind();
  d["precision"] = PrecisionName(model.precision());
  d["rows"] = info.fit_rows;
  d["dims"] = model.dim();
  d["obs_dim"] = info.obs_dim;
  d["act_dim"] = info.act_dim;
  d["traj_len"] = info.traj_len;
  d["trajectories"] = info.traj_len > 0 ? info.fit_rows / info.traj_len : 0;
  d["seed"] = info.seed;
  d["fit_seconds"] = info.fit_seconds;
  d["tau"] = model.transform().tau;
  d["reward_power"] = model.transform().power;
  d["tau_rule"] = info.tau_rule;
  if (info.tau_rule == "calibrated") {
    d["calibration_q"] = info.calibration_q;
    d["calibration_r"] = info.calibration_r;
  }
  d["held_out_reward_quantiles_10_50_90"] = info.held_out_reward_quantiles;
  d["in_sample_reward_quantiles_10_50_90"] = info.in_sample_reward_quantiles;
  py::dict parameters;
  for (const auto& [key, value] : model.estimator().Describe()) parameters[py::str(key)] = DescValueToPython(value);
  d["parameters"] = parameters;
  return d;
}

ModelPtr Fit(const std::string& estimator, const py::handle& obs, const py::handle& act, int traj_len,
             uint64_t seed, const py::object& tau, double calibration_q, double calibration_r, long long threads,
             const py::kwargs& options) {
  FitConfig config;
  config.estimator = estimator;
  config.seed = seed;
  config.traj_len = traj_len;
  config.calibration_q = calibration_q;
  config.calibration_r = calibration_r;
  EVB_THROW_UNLESS(traj_len > 0, "non-positive --traj-len " << traj_len << " (rows per expert trajectory, e.g. 1000)");
  SetTau(&config, tau);
  for (const auto& [key, value] : options) AddOption(&config.options, key.cast<std::string>(), value);
  // unknown estimator or options fail here, before the data is looked at (as reward_fit)
  MakeEstimator(config.estimator, config.options);
  const RowsView obs_rows(obs, "obs"), act_rows(act, "act");
  const auto thread_limit = cli::LimitThreads(threads, "threads");
  py::gil_scoped_release unlocked;
  return std::make_shared<RewardModel>(FitRewardModel(obs_rows.rows(), act_rows.rows(), config));
}

py::tuple Score(const RewardModel& model, const py::handle& obs, const py::handle& act) {
  const RowsView obs_rows(obs, "obs"), act_rows(act, "act");
  // the checks and messages of reward_score
  EVB_THROW_UNLESS(obs_rows.columns() == model.info().obs_dim,
                   "obs: observations have " << obs_rows.columns() << " columns but the model expects obs_dim "
                                             << model.info().obs_dim);
  EVB_THROW_UNLESS(act_rows.columns() == model.info().act_dim,
                   "act: actions have " << act_rows.columns() << " columns but the model expects act_dim "
                                        << model.info().act_dim);
  Vector omega, reward;
  {
    py::gil_scoped_release unlocked;
    RequireFinite(obs_rows.rows(), "obs");
    RequireFinite(act_rows.rows(), "act");
    const RowMatrix rows = ConcatRows(obs_rows.rows(), act_rows.rows());
    model.Score(rows, &omega, &reward);
  }
  return py::make_tuple(ToNumpy(omega), ToNumpy(reward));
}

py::tuple ScoreRows(const RewardModel& model, const py::handle& rows) {
  const RowsView view(rows, "rows");
  EVB_THROW_UNLESS(view.columns() == model.dim(), "rows: " << view.columns() << " columns but the model expects "
                                                           << model.dim() << " (obs_dim + act_dim)");
  Vector omega, reward;
  {
    py::gil_scoped_release unlocked;
    RequireFinite(view.rows(), "rows");
    model.Score(view.rows(), &omega, &reward);
  }
  return py::make_tuple(ToNumpy(omega), ToNumpy(reward));
}
}  // namespace

void BindModel(py::module_& m) {
  py::class_<RewardModel, ModelPtr>(m, "Model",
                                    "A fitted support model: standardiser, estimator and reward transform.")
      .def("score", &Score, py::arg("obs"), py::arg("act"),
           "(omega, reward) float64 arrays for the rows [obs, act]; as reward_score.")
      .def("score_rows", &ScoreRows, py::arg("rows"),
           "(omega, reward) for rows that are already [obs, act] side by side (no concatenation).")
      .def(
          "save",
          [](const RewardModel& model, const std::string& path) {
            py::gil_scoped_release unlocked;
            SaveModel(path, model);
          },
          py::arg("path"), "Writes the model file (atomically), as reward_fit --out.")
      .def(
          "to_bytes",
          [](const RewardModel& model) {
            const std::vector<uint8_t> bytes = model.Serialize();
            return py::bytes(reinterpret_cast<const char*>(bytes.data()), bytes.size());
          },
          "The model file's bytes.")
      .def_property_readonly("info", &InfoDict, "What reward_fit --json prints about the model.")
      .def_property_readonly("obs_dim", [](const RewardModel& model) { return model.info().obs_dim; })
      .def_property_readonly("act_dim", [](const RewardModel& model) { return model.info().act_dim; })
      .def_property_readonly("estimator", [](const RewardModel& model) { return model.estimator().kind(); })
      .def_property_readonly("tau", [](const RewardModel& model) { return model.transform().tau; })
      .def("__repr__", [](const RewardModel& model) {
        return "<evb.Model " + model.estimator().kind() + " obs_dim=" + std::to_string(model.info().obs_dim) +
               " act_dim=" + std::to_string(model.info().act_dim) + ">";
      });

  m.def("fit", &Fit, py::arg("estimator"), py::arg("obs"), py::arg("act"), py::kw_only(),
        py::arg("traj_len") = 1000, py::arg("seed") = 0, py::arg("tau") = py::none(),
        py::arg("calibration_q") = 0.9, py::arg("calibration_r") = 0.9, py::arg("threads") = 0,
        "Fits a support model on expert rows [obs, act] (whole trajectories of traj_len rows), as reward_fit.\n"
        "tau: None (the estimator's default rule), a positive number (fixed) or \"calibrate\".\n"
        "threads: TBB threads for the fit (0: all cores), as reward_fit --threads.\n"
        "Other keyword arguments are the estimator's options (basis=\"rff\", features=256, min_leaf=5, ...).");
  m.def(
      "load",
      [](const std::string& path) {
        py::gil_scoped_release unlocked;
        return std::make_shared<RewardModel>(LoadModel(path));
      },
      py::arg("path"), "Reads a model file written by reward_fit or Model.save.");
  m.def(
      "_borrows", [](const py::handle& array) { return RowsView(array, "array").borrowed(); }, py::arg("array"),
      "Whether an array argument is read in place (C-contiguous float64 2-D) rather than converted.");
}

}  // namespace evb::python

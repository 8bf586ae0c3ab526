// Env and VecEnv: the project's MuJoCo environments for Python (python/evb/envs.py gives them
// Gymnasium's API). Episode seeds come from a generator seeded once, so a seed fixes every episode.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <tbb/parallel_for.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/base/check.h"
#include "core/base/random.h"
#include "learning/sim/environment.h"
#include "learning/sim/locomotion.h"
#include "python/bindings/arrays.h"
#include "python/bindings/bindings.h"

namespace py = pybind11;

namespace evb::python {

namespace {
// one environment and the generator of its episodes' reset seeds
struct SeededEnv {
  std::unique_ptr<sim::Environment> env;
  Rng episodes;
  bool started = false;

  SeededEnv(const std::string& name, uint64_t seed) : env(sim::MakeEnvironment(name)), episodes(seed) {}

  // reset(seed) restarts the generator, as Gymnasium's reset(seed=...) reseeds
  Eigen::VectorXd Reset(std::optional<uint64_t> seed) {
    if (seed) episodes.seed(*seed);
    started = true;
    return env->Reset(episodes());
  }
};

class NativeEnv {
 public:
  NativeEnv(const std::string& name, uint64_t seed) : env_(name, seed) {}

  py::array_t<double> Reset(std::optional<uint64_t> seed) {
    Eigen::VectorXd obs;
    {
      py::gil_scoped_release unlocked;
      obs = env_.Reset(seed);
    }
    return ToNumpy(obs);
  }

  py::tuple Step(const py::handle& action) {
    EVB_THROW_UNLESS(env_.started, "step before reset: call reset() first");
    const Vector a = VectorArgument(action, "action", env_.env->act_dim());
    sim::StepResult r;
    {
      py::gil_scoped_release unlocked;
      r = env_.env->Step(a);
    }
    return py::make_tuple(ToNumpy(r.observation), r.reward, r.terminated, r.truncated);
  }

  const sim::Environment& env() const { return *env_.env; }

 private:
  SeededEnv env_;
};

// n environments stepped together on TBB's threads; an episode that ends is reset in the same
// step (its last observation returned beside), as Gymnasium's vector environments do
class NativeVecEnv {
 public:
  NativeVecEnv(const std::string& name, int n, uint64_t seed) {
    EVB_THROW_UNLESS(n > 0, "make_vec: n must be positive, got " << n);
    // environment i is make(name, seed + i): a vector of n is n single environments stepped at once
    for (int i = 0; i < n; ++i) envs_.push_back(std::make_unique<SeededEnv>(name, seed + i));
  }

  py::array_t<double> Reset(std::optional<uint64_t> seed) {
    const int n = size(), obs_dim = envs_[0]->env->obs_dim();
    RowMatrix obs(n, obs_dim);
    {
      py::gil_scoped_release unlocked;
      tbb::parallel_for(0, n, [&](int i) {
        obs.row(i) = envs_[i]->Reset(seed ? std::optional<uint64_t>(*seed + i) : std::nullopt).transpose();
      });
    }
    return ToNumpy(obs);
  }

  // (obs, reward, terminated, truncated, final_obs): final_obs holds the last observation of the
  // episodes that ended (rows of the others are NaN)
  py::tuple Step(const py::handle& actions) {
    for (const auto& e : envs_) EVB_THROW_UNLESS(e->started, "step before reset: call reset() first");
    const RowsView a(actions, "actions");
    const int n = size(), obs_dim = envs_[0]->env->obs_dim(), act_dim = envs_[0]->env->act_dim();
    EVB_THROW_UNLESS(a.count() == n && a.columns() == act_dim, "actions must have shape (" << n << ", " << act_dim
                                                                                           << "), got (" << a.count()
                                                                                           << ", " << a.columns()
                                                                                           << ")");
    Outcome out(n, obs_dim);
    {
      py::gil_scoped_release unlocked;
      StepAll(a.rows(), &out);
    }
    const RowMatrix& obs = out.obs;
    const RowMatrix& final_obs = out.final_obs;
    const Vector& reward = out.reward;
    const std::vector<uint8_t>& terminated = out.terminated;
    const std::vector<uint8_t>& truncated = out.truncated;
    py::array_t<bool> term(n), trunc(n);
    for (int i = 0; i < n; ++i) {
      term.mutable_at(i) = terminated[i] != 0;
      trunc.mutable_at(i) = truncated[i] != 0;
    }
    return py::make_tuple(ToNumpy(obs), ToNumpy(reward), term, trunc, ToNumpy(final_obs));
  }

  // the C++ reference of bench/python_bench.py: `steps` vector steps of zero actions taken by
  // StepAll without Python in between; returns the seconds taken
  double TimeZeroActionSteps(int steps) {
    for (const auto& e : envs_) EVB_THROW_UNLESS(e->started, "step before reset: call reset() first");
    const int n = size();
    const RowMatrix zero = RowMatrix::Zero(n, envs_[0]->env->act_dim());
    Outcome out(n, envs_[0]->env->obs_dim());
    py::gil_scoped_release unlocked;
    const auto start = std::chrono::steady_clock::now();
    for (int k = 0; k < steps; ++k) StepAll(zero, &out);
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }

  int size() const { return static_cast<int>(envs_.size()); }
  const sim::Environment& env() const { return *envs_[0]->env; }

 private:
  struct Outcome {
    Outcome(int n, int obs_dim)
        : obs(n, obs_dim), final_obs(n, obs_dim), reward(n), terminated(n), truncated(n) {}
    RowMatrix obs, final_obs;
    Vector reward;
    std::vector<uint8_t> terminated, truncated;
  };

  // one step of every environment on TBB's threads (no GIL needed)
  void StepAll(RowsRef actions, Outcome* out) {
    out->final_obs.setConstant(std::nan(""));
    tbb::parallel_for(0, size(), [&](int i) {
      const Vector action = actions.row(i).transpose();
      sim::StepResult r = envs_[i]->env->Step(action);
      out->reward(i) = r.reward;
      out->terminated[i] = r.terminated;
      out->truncated[i] = r.truncated;
      if (r.terminated || r.truncated) {
        out->final_obs.row(i) = r.observation.transpose();
        r.observation = envs_[i]->Reset(std::nullopt);
      }
      out->obs.row(i) = r.observation.transpose();
    });
  }

  std::vector<std::unique_ptr<SeededEnv>> envs_;
};

// the properties Env and VecEnv share (those of one environment)
template <typename Class>
void DefineShape(py::class_<Class>& c) {
  c.def_property_readonly("name", [](const Class& e) { return e.env().name(); })
      .def_property_readonly("obs_dim", [](const Class& e) { return e.env().obs_dim(); })
      .def_property_readonly("act_dim", [](const Class& e) { return e.env().act_dim(); })
      .def_property_readonly("max_episode_steps", [](const Class& e) { return e.env().max_episode_steps(); })
      .def_property_readonly("action_low", [](const Class& e) { return ToNumpy(Vector(e.env().action_low())); })
      .def_property_readonly("action_high", [](const Class& e) { return ToNumpy(Vector(e.env().action_high())); });
}
}  // namespace

void BindEnvs(py::module_& m) {
  py::class_<NativeEnv> env(m, "Env", "One of the project's MuJoCo environments (use evb.envs.make).");
  env.def(py::init<const std::string&, uint64_t>(), py::arg("name"), py::arg("seed") = 0)
      .def("reset", &NativeEnv::Reset, py::arg("seed") = py::none(), "Starts an episode; returns the observation.")
      .def("step", &NativeEnv::Step, py::arg("action"), "(obs, reward, terminated, truncated)");
  DefineShape(env);

  py::class_<NativeVecEnv> vec(m, "VecEnv", "n environments stepped on C++ threads (use evb.envs.make_vec).");
  vec.def(py::init<const std::string&, int, uint64_t>(), py::arg("name"), py::arg("n"), py::arg("seed") = 0)
      .def("reset", &NativeVecEnv::Reset, py::arg("seed") = py::none(), "Starts every episode; (n, obs_dim).")
      .def("step", &NativeVecEnv::Step, py::arg("actions"),
           "(obs, reward, terminated, truncated, final_obs); ended episodes are reset in the same step")
      .def_property_readonly("num_envs", &NativeVecEnv::size)
      .def("_time_zero_action_steps", &NativeVecEnv::TimeZeroActionSteps, py::arg("steps"),
           "Seconds for `steps` vector steps of zero actions stepped from C++ alone (the benchmark's reference).");
  DefineShape(vec);

  m.def("environment_names", [] { return sim::EnvironmentNames(); }, "The environments make() knows.");
}

}  // namespace evb::python

// The learning environment's bindings (swarmfield/env.py wraps them; docs/learning.md): one
// environment with its array path, and a batch of them stepped on the thread pool with the GIL
// released. Every output is a read-only NumPy view of arrays the C++ side allocated once, created
// once here, so a step makes no Python object but its result tuple.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "bindings.hpp"

#include <swarm/common/hash.hpp>
#include <swarm/learning/env_params.hpp>
#include <swarm/learning/swarm_env.hpp>
#include <swarm/learning/vector_env.hpp>
#include <swarm/scenario/recorder.hpp>

#include <memory>
#include <string>
#include <vector>

namespace py = pybind11;
namespace sc = swarm::scenario;
namespace ln = swarm::learning;

namespace swarm::python {
namespace {

// A read-only C-contiguous view of `data` (shape as given), keeping `base` alive.
template <class T>
py::array readOnlyArray(const T* data, const std::vector<py::ssize_t>& shape, const py::handle& base,
                        py::dtype dtype = py::dtype::of<T>()) {
  std::vector<py::ssize_t> strides(shape.size());
  py::ssize_t stride = static_cast<py::ssize_t>(sizeof(T));
  for (std::size_t k = shape.size(); k-- > 0;) {
    strides[k] = stride;
    stride *= shape[k];
  }
  py::array view(dtype, shape, strides, data, base);
  py::detail::array_proxy(view.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return view;
}

std::string shapeText(const py::array& a) {
  std::string text = "(";
  for (py::ssize_t k = 0; k < a.ndim(); ++k) text += (k ? ", " : "") + std::to_string(a.shape(k));
  return text + (a.ndim() == 1 ? ",)" : ")");
}

// The actions as a C-contiguous float32 or float64 array of exactly `shape`; InputError (ValueError)
// naming what is wrong: not an array of numbers, a dtype that is not floating point, the shape.
py::array checkedActions(const py::handle& actions, const std::vector<py::ssize_t>& shape, const std::string& what) {
  py::array a;
  if (py::isinstance<py::array>(actions)) {
    a = py::reinterpret_borrow<py::array>(actions);
  } else {
    try {
      a = py::array::ensure(actions);
    } catch (py::error_already_set&) {
    }
    if (!a) throw InputError(what + ": actions must be an array of velocity targets (m/s), got a " +
                             std::string(py::str(actions.get_type().attr("__name__"))));
  }
  const py::dtype dt = a.dtype();
  if (dt.kind() != 'f' || (dt.itemsize() != 4 && dt.itemsize() != 8))
    throw InputError(what + ": actions have dtype " + std::string(py::str(static_cast<const py::object&>(dt))) +
                     "; give float32 or float64 velocity targets (m/s)");
  bool same = a.ndim() == static_cast<py::ssize_t>(shape.size());
  for (std::size_t k = 0; same && k < shape.size(); ++k) same = a.shape(static_cast<py::ssize_t>(k)) == shape[k];
  if (!same) {
    std::string expected = "(";
    for (std::size_t k = 0; k < shape.size(); ++k) expected += (k ? ", " : "") + std::to_string(shape[k]);
    throw InputError(what + ": actions have shape " + shapeText(a) + "; expected " + expected + ")");
  }
  if (dt.itemsize() == 4) return py::array_t<float, py::array::c_style>::ensure(a);
  return py::array_t<double, py::array::c_style>::ensure(a);
}

template <class Env>
void stepWith(Env& env, const py::array& actions) {
  if (actions.dtype().itemsize() == 4) {
    const float* data = static_cast<const float*>(actions.data());
    py::gil_scoped_release release;
    env.step(data);
  } else {
    const double* data = static_cast<const double*>(actions.data());
    py::gil_scoped_release release;
    env.step(data);
  }
}

py::dict layoutDict(const ln::ObservationLayout& l) {
  py::dict d;
  d["own"] = py::make_tuple(l.own, ln::ObservationLayout::kOwnSize);
  d["patch_hat"] = py::make_tuple(l.patch_hat, l.patch_cells);
  d["patch_star"] = py::make_tuple(l.patch_star, l.patch_cells);
  d["neighbours"] = py::make_tuple(l.neighbours, l.neighbour_slots * l.neighbour_features);
  d["neighbour_slots"] = l.neighbour_slots;
  d["neighbour_features"] = l.neighbour_features;
  d["size"] = l.size;
  return d;
}

// One environment: the C++ SwarmEnv, its views, its renderer.
class EnvHandle {
 public:
  explicit EnvHandle(const ConfigHandle& config) : env_(std::make_shared<ln::SwarmEnv>(config.config)) {
    const py::capsule base(new std::shared_ptr<ln::SwarmEnv>(env_),
                           [](void* p) { delete static_cast<std::shared_ptr<ln::SwarmEnv>*>(p); });
    const py::ssize_t n = env_->agents(), d = env_->layout().size;
    observations_ = readOnlyArray(env_->outputs().observations, {n, d}, base);
    rewards_ = readOnlyArray(env_->outputs().rewards, {n}, base);
    reward_terms_ = readOnlyArray(env_->outputs().reward_terms, {n, static_cast<py::ssize_t>(ln::kRewardTerms)}, base);
  }

  ln::SwarmEnv& env() { return *env_; }
  const ln::SwarmEnv& env() const { return *env_; }

  void reset(std::uint64_t seed) {
    py::gil_scoped_release release;
    env_->reset(seed);
  }

  py::tuple stepArrays(const py::handle& actions) {
    const py::array a = checkedActions(actions, {env_->agents(), 2}, "step_arrays");
    stepWith(*env_, a);
    return py::make_tuple(observations_, rewards_, env_->terminated(), env_->truncated());
  }

  // `periods` steps with the same actions, without returning to Python (the benchmark's C++ side).
  void stepRepeat(const py::handle& actions, int periods) {
    const py::array a = checkedActions(actions, {env_->agents(), 2}, "step_repeat");
    for (int k = 0; k < periods; ++k) stepWith(*env_, a);
  }

  py::array render(const std::string& layout, int width, int height) {
    return renderFrame(renderer_, env_->simulation(), env_->config(), layout, width, height);
  }

  py::dict metrics() const {  // the simulation's metrics.csv row now (without the evaluation metrics)
    const sc::Simulation& simulation = env_->simulation();
    const std::vector<std::string> columns = sc::RunRecorder::metricsColumns(simulation, nullptr);
    std::vector<double> values(columns.size());
    sc::RunRecorder::metricsValues(simulation, nullptr, values.data());
    py::dict d;
    for (std::size_t k = 0; k < columns.size(); ++k) d[py::str(columns[k])] = values[k];
    return d;
  }

  py::array observations_, rewards_, reward_terms_;

 private:
  std::shared_ptr<ln::SwarmEnv> env_;
  std::unique_ptr<render::Renderer> renderer_;
};

class VectorEnvHandle {
 public:
  VectorEnvHandle(const ConfigHandle& config, int simulations)
      : batch_(std::make_shared<ln::VectorEnv>(simulations, config.config)) {
    const py::capsule base(new std::shared_ptr<ln::VectorEnv>(batch_),
                           [](void* p) { delete static_cast<std::shared_ptr<ln::VectorEnv>*>(p); });
    ln::VectorEnv& b = *batch_;
    const py::ssize_t m = b.simulations(), n = b.agents(), d = b.layout().size;
    observations_ = readOnlyArray(b.observations(), {m, n, d}, base);
    final_observations_ = readOnlyArray(b.finalObservations(), {m, n, d}, base);
    rewards_ = readOnlyArray(b.rewards(), {m, n}, base);
    reward_terms_ = readOnlyArray(b.rewardTerms(), {m, n, static_cast<py::ssize_t>(ln::kRewardTerms)}, base);
    terminated_ = readOnlyArray(b.terminated(), {m}, base, py::dtype("bool"));
    truncated_ = readOnlyArray(b.truncated(), {m}, base, py::dtype("bool"));
    metrics_ = readOnlyArray(b.metrics(), {m}, base);
    episodes_ = readOnlyArray(b.episodes(), {m}, base);
    episode_steps_ = readOnlyArray(b.episodeSteps(), {m}, base);
    seeds_ = readOnlyArray(b.seeds(), {m}, base);
  }

  ln::VectorEnv& batch() { return *batch_; }

  void reset(std::uint64_t seed) {
    py::gil_scoped_release release;
    batch_->reset(seed);
  }

  py::tuple step(const py::handle& actions) {
    const py::array a = checkedActions(actions, {batch_->simulations(), batch_->agents(), 2}, "VectorEnv.step");
    stepWith(*batch_, a);
    return py::make_tuple(observations_, rewards_, terminated_, truncated_);
  }

  void stepRepeat(const py::handle& actions, int periods) {
    const py::array a = checkedActions(actions, {batch_->simulations(), batch_->agents(), 2}, "step_repeat");
    for (int k = 0; k < periods; ++k) stepWith(*batch_, a);
  }

  py::array observations_, final_observations_, rewards_, reward_terms_, terminated_, truncated_, metrics_, episodes_,
      episode_steps_, seeds_;

 private:
  std::shared_ptr<ln::VectorEnv> batch_;
};

py::list agentNames(const ln::SwarmEnv& env) {
  py::list names;
  for (int p = 0; p < env.agents(); ++p) names.append(env.agentName(p));
  return names;
}

py::array_t<int> robotOfAgent(const ln::SwarmEnv& env) {
  py::array_t<int> out(env.agents());
  for (int p = 0; p < env.agents(); ++p) out.mutable_at(p) = env.robotOfAgent(p);
  return out;
}

}  // namespace

void bindLearning(py::module_& m) {
  static py::exception<ln::ResetNeeded> reset_needed(m, "ResetNeeded", PyExc_RuntimeError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const ln::ResetNeeded& e) {
      PyErr_SetString(reset_needed.ptr(), e.what());
    }
  });

  m.def("_env_set", [](ConfigHandle& c, const std::string& key, py::handle value) {
    ln::setEnvParameter(c.config, key, toText(value), "environment");
  });
  m.def("_env_get", [](const ConfigHandle& c, const std::string& key) {
    const sc::ParameterSpec* spec = ln::findEnvParameter(key);
    if (spec == nullptr) throw InputError("environment: unknown parameter '" + key + "'");
    return spec->format(c.config);
  });
  m.def("_is_env_parameter", [](const std::string& key) { return ln::findEnvParameter(key) != nullptr; });
  m.def("_env_parameters", [] {
    py::list out;
    const sc::ScenarioConfig defaults;
    for (const sc::ParameterSpec& spec : ln::envParameterSpecs()) out.append(parameterRow(spec, defaults));
    return out;
  });
  m.def("_derived_seed", &ln::derivedSeed, py::arg("batch_seed"), py::arg("simulation"), py::arg("episode"));

  py::class_<EnvHandle>(m, "_Env")
      .def(py::init<const ConfigHandle&>())
      .def("reset", &EnvHandle::reset, py::arg("seed"))
      .def("step_arrays", &EnvHandle::stepArrays, py::arg("actions"))
      .def("_step_repeat", &EnvHandle::stepRepeat, py::arg("actions"), py::arg("periods"))
      .def("render", &EnvHandle::render, py::arg("layout"), py::arg("width"), py::arg("height"))
      .def("metrics", &EnvHandle::metrics)
      .def_readonly("observations", &EnvHandle::observations_)
      .def_readonly("rewards", &EnvHandle::rewards_)
      .def_readonly("reward_terms", &EnvHandle::reward_terms_)
      .def_property_readonly("started", [](const EnvHandle& h) { return h.env().started(); })
      .def_property_readonly("terminated", [](const EnvHandle& h) { return h.env().terminated(); })
      .def_property_readonly("truncated", [](const EnvHandle& h) { return h.env().truncated(); })
      .def_property_readonly("done", [](const EnvHandle& h) { return h.env().done(); })
      .def_property_readonly("metric", [](const EnvHandle& h) { return h.env().metric(); })
      .def_property_readonly("initial_metric", [](const EnvHandle& h) { return h.env().initialMetric(); })
      .def_property_readonly("episode_steps", [](const EnvHandle& h) { return h.env().episodeSteps(); })
      .def_property_readonly("seed", [](const EnvHandle& h) { return h.env().seed(); })
      .def_property_readonly("time", [](const EnvHandle& h) { return h.env().simulation().state().time_s; })
      .def_property_readonly("agents", [](const EnvHandle& h) { return h.env().agents(); })
      .def_property_readonly("agents_b", [](const EnvHandle& h) { return h.env().agentsOfTypeB(); })
      .def_property_readonly("agent_names", [](const EnvHandle& h) { return agentNames(h.env()); })
      .def_property_readonly("robot_of_agent", [](const EnvHandle& h) { return robotOfAgent(h.env()); })
      .def_property_readonly("layout", [](const EnvHandle& h) { return layoutDict(h.env().layout()); })
      .def_property_readonly("action_bound", [](const EnvHandle& h) { return h.env().actionBound_m_per_s(); })
      .def_property_readonly("metric_name", [](const EnvHandle& h) { return ln::metricName(h.env().params().metric); })
      .def_property_readonly("episode_periods", [](const EnvHandle& h) { return h.env().params().episode_periods; })
      .def_property_readonly("warnings", [](const EnvHandle& h) { return h.env().simulation().warnings(); })
      .def("positions_hash", [](const EnvHandle& h) {
        return std::to_string(hashArray(h.env().simulation().state().positions_m));
      })
      .def("state", [](const EnvHandle& h) {  // positions and velocities (m, m/s) in agent order, a copy
        const ln::SwarmEnv& e = h.env();
        const sc::SimulationState& s = e.simulation().state();
        py::array_t<double> out({static_cast<py::ssize_t>(e.agents()), static_cast<py::ssize_t>(4)});
        double* o = out.mutable_data();
        for (int p = 0; p < e.agents(); ++p) {
          const int i = e.robotOfAgent(p);
          o[4 * p] = s.positions_m(i, 0);
          o[4 * p + 1] = s.positions_m(i, 1);
          o[4 * p + 2] = s.velocities_m_per_s(i, 0);
          o[4 * p + 3] = s.velocities_m_per_s(i, 1);
        }
        return out;
      });

  py::class_<VectorEnvHandle>(m, "_VectorEnv")
      .def(py::init<const ConfigHandle&, int>(), py::arg("config"), py::arg("simulations"))
      .def("reset", &VectorEnvHandle::reset, py::arg("seed"))
      .def("step", &VectorEnvHandle::step, py::arg("actions"))
      .def("_step_repeat", &VectorEnvHandle::stepRepeat, py::arg("actions"), py::arg("periods"))
      .def_readonly("observations", &VectorEnvHandle::observations_)
      .def_readonly("final_observations", &VectorEnvHandle::final_observations_)
      .def_readonly("rewards", &VectorEnvHandle::rewards_)
      .def_readonly("reward_terms", &VectorEnvHandle::reward_terms_)
      .def_readonly("terminated", &VectorEnvHandle::terminated_)
      .def_readonly("truncated", &VectorEnvHandle::truncated_)
      .def_readonly("metrics", &VectorEnvHandle::metrics_)
      .def_readonly("episodes", &VectorEnvHandle::episodes_)
      .def_readonly("episode_steps", &VectorEnvHandle::episode_steps_)
      .def_readonly("seeds", &VectorEnvHandle::seeds_)
      .def_property_readonly("started", [](VectorEnvHandle& h) { return h.batch().started(); })
      .def_property_readonly("simulations", [](VectorEnvHandle& h) { return h.batch().simulations(); })
      .def_property_readonly("batch_seed", [](VectorEnvHandle& h) { return h.batch().batchSeed(); })
      .def("positions_hash", [](VectorEnvHandle& h, int j) {
        if (j < 0 || j >= h.batch().simulations())
          throw InputError("positions_hash: simulation " + std::to_string(j) + ": allowed 0 to " +
                           std::to_string(h.batch().simulations() - 1));
        return std::to_string(hashArray(h.batch().env(j).simulation().state().positions_m));
      });
}

}  // namespace swarm::python

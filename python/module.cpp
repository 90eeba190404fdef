// The swarmfield Python extension (_swarmfield): the library's configuration, simulation, parts
// and outputs, with NumPy views of the state (no copies). The package swarmfield/__init__.py wraps
// it in a friendlier surface; docs/python.md is the reference.
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "bindings.hpp"

#include <swarm/common/format.hpp>
#include <swarm/common/hash.hpp>
#include <swarm/common/stop.hpp>
#include <swarm/control/assignment.hpp>
#include <swarm/common/text.hpp>
#include <swarm/render/renderer.hpp>
#include <swarm/scenario/config.hpp>
#include <swarm/scenario/factory.hpp>
#include <swarm/scenario/recorder.hpp>
#include <swarm/scenario/registry.hpp>
#include <swarm/scenario/run.hpp>
#include <swarm/scenario/simulation.hpp>

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

namespace py = pybind11;
namespace sc = swarm::scenario;

namespace swarm::python {

ConfigHandle ConfigHandle::of(const std::string& scenario) {
  return ConfigHandle{sc::scenarioDefaults(sc::builtinScenario(scenario))};
}

std::string toText(const py::handle& value) {
  if (py::isinstance<py::bool_>(value)) return value.cast<bool>() ? "true" : "false";
  // NumPy values (np.int64, np.float32, np.bool_, arrays) are not Python ints, floats or bools: read
  // by their kind, a float at its own precision's shortest text (np.float32(0.1) is "0.1").
  if (py::hasattr(value, "dtype") && py::hasattr(value, "ndim")) {
    const std::string kind = py::str(value.attr("dtype").attr("kind"));
    if (kind == "c")
      throw InputError("a complex value (" + std::string(py::repr(value)) + ") is not a real number");
    if (value.attr("ndim").cast<int>() > 0) {
      std::string text;
      for (const auto& item : value) text += (text.empty() ? "" : ",") + toText(item);
      return text;
    }
    if (kind == "b") return value.attr("item")().cast<bool>() ? "true" : "false";
    if (kind == "i" || kind == "u" || kind == "f" || kind == "U") return py::str(value);
  }
  if (PyComplex_Check(value.ptr()))
    throw InputError("a complex value (" + std::string(py::repr(value)) + ") is not a real number");
  if (py::isinstance<py::str>(value)) return value.cast<std::string>();
  if (py::isinstance<py::int_>(value)) return std::string(py::str(value));
  if (py::isinstance<py::float_>(value)) {
    const double v = value.cast<double>();
    return std::isinf(v) ? (v > 0 ? "inf" : "-inf") : formatNumber(v);
  }
  if (py::isinstance<py::list>(value) || py::isinstance<py::tuple>(value)) {
    std::string text;
    for (const auto& item : value) text += (text.empty() ? "" : ",") + toText(item);
    return text;
  }
  throw InputError("unsupported value of type " + std::string(py::str(value.get_type().attr("__name__"))) +
                          " (give a number, a string, a bool or a list)");
}

py::dict parameterRow(const sc::ParameterSpec& spec, const sc::ScenarioConfig& defaults) {
  py::dict d;
  d["name"] = spec.name;
  d["unit"] = spec.unit;
  d["help"] = spec.help;
  d["allowed"] = spec.allowed;
  d["section"] = spec.section;
  d["default"] = spec.format(defaults);
  return d;
}

py::array renderFrame(std::unique_ptr<render::Renderer>& renderer, const sc::Simulation& simulation,
                      const sc::ScenarioConfig& config, const std::string& layout, int width, int height) {
  const render::Layout panels = render::parseLayout(layout);
  const sc::RenderParams& options = config.params<sc::RenderParams>();
  sc::checkPanels(panels, options.local_robot, simulation.model().robots, simulation.estimatorTraits().local_estimates,
                  simulation.model().parts.estimator);
  if (!renderer || renderer->width() != width || renderer->height() != height)
    renderer = std::make_unique<render::Renderer>(width, height);
  const render::Image& image = renderer->renderFrame(sc::RunRecorder::snapshot(simulation, options), panels);
  py::array_t<std::uint8_t> out({image.height, image.width, 3});
  std::memcpy(out.mutable_data(), image.rgb.data(), image.rgb.size());
  return out;
}

}  // namespace swarm::python

namespace {

using swarm::python::ConfigHandle;
using swarm::python::toText;

// Raised when a Python controller fails; carries the period in its message.
class ControllerError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A read-only NumPy view of an Eigen array owned by `base` (its memory stays put: the simulation
// allocates its state once).
template <class Matrix>
py::array readOnlyView(const Matrix& m, py::handle base) {
  py::array view;
  if constexpr (Matrix::ColsAtCompileTime == 1) {
    view = py::array(py::dtype::of<double>(), {static_cast<py::ssize_t>(m.size())}, {sizeof(double)}, m.data(), base);
  } else {
    view = py::array(py::dtype::of<double>(), {static_cast<py::ssize_t>(m.rows()), static_cast<py::ssize_t>(m.cols())},
                     {static_cast<py::ssize_t>(m.cols() * sizeof(double)), static_cast<py::ssize_t>(sizeof(double))}, m.data(),
                     base);
  }
  py::detail::array_proxy(view.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return view;
}

using SimulationPtr = std::shared_ptr<sc::Simulation>;

// The base object of views: it keeps their simulation, and so their memory, alive (after a reset
// the old views show the state at the reset rather than freed memory).
py::capsule keeper(SimulationPtr simulation) {
  return py::capsule(new SimulationPtr(std::move(simulation)), [](void* p) { delete static_cast<SimulationPtr*>(p); });
}

py::dict gridInfo(const swarm::control::Grid& g) {
  py::dict d;
  d["nx"] = g.nx;
  d["ny"] = g.ny;
  d["width_m"] = g.width_m;
  d["height_m"] = g.height_m;
  d["dx_m"] = g.dx();
  d["dy_m"] = g.dy();
  py::array_t<double> x(g.nx), y(g.ny);
  for (int i = 0; i < g.nx; ++i) x.mutable_at(i) = g.cellCenterX(i);
  for (int i = 0; i < g.ny; ++i) y.mutable_at(i) = g.cellCenterY(i);
  d["x_m"] = x;
  d["y_m"] = y;
  return d;
}

using RealArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

// `value` as a C-ordered float64 array, without NumPy's silent casts: complex values (which a cast
// would cut to their real part, with only a ComplexWarning) are refused naming `what`. Null when
// the value is not numeric at all (the caller names its type or shape).
RealArray realArray(const py::handle& value, const std::string& what) {
  py::array raw;
  try {
    raw = py::array::ensure(value);  // its own dtype: a list of complex numbers stays complex
  } catch (py::error_already_set&) {
  }
  if (raw && raw.dtype().kind() == 'c')
    throw swarm::InputError(what + ": complex values; give real numbers (the imaginary part would be lost)");
  RealArray array;
  if (!raw) return array;
  try {
    array = RealArray::ensure(raw);
  } catch (py::error_already_set&) {
  }
  return array;
}

// A law written in Python: fn(positions, p_hat, p_star, grid) -> N x 2 velocity targets (m/s), or a
// tuple (targets, vx, vy) with the law's own field on the grid (ny x nx, m/s: rendered and written to
// fields/ like a built-in law's). Called once a period with the GIL held, on read-only views of the
// state; the loop then applies the speed limit, the guards and the plant as to any law.
class PythonController final : public sc::Controller {
 public:
  // owner: the simulation that will own this controller (weak, or it would keep itself alive);
  // steps: its period counter.
  PythonController(py::function fn, std::weak_ptr<sc::Simulation> owner, py::dict grid, const std::int64_t& steps)
      : fn_(std::move(fn)), owner_(std::move(owner)), grid_(std::move(grid)), steps_(steps) {}
  // sf.run's simulation ends on its worker thread: the law's Python objects are released with the GIL.
  ~PythonController() override {
    py::gil_scoped_acquire gil;
    fn_.dec_ref();  // released here, under the GIL; the members' destructors then hold nothing
    fn_.release();
    grid_.dec_ref();
    grid_.release();
  }

  void compute(const sc::ControlInput& in, sc::ControlOutput& out, sc::StageTimer&) override {
    py::gil_scoped_acquire gil;
    const auto period = [&] { return "period " + std::to_string(steps_) + " (t = " + swarm::formatNumber(in.time_s) + " s)"; };
    const py::capsule base = keeper(owner_.lock());
    py::object result;
    try {
      result = fn_(readOnlyView(in.swarm.positions_m, base), readOnlyView(in.p_hat, base),
                   readOnlyView(in.p_star, base), grid_);
    } catch (py::error_already_set& e) {
      // Ctrl-C while the law runs (on the advancing thread, where Python runs its handler) is a stop
      // like any other, not the law's error: advance and set_controller raise KeyboardInterrupt.
      if (e.matches(PyExc_KeyboardInterrupt)) throw swarm::StopRequested(SIGINT, "the Python controller");
      throw ControllerError("the Python controller raised at " + period() + ": " + std::string(e.what()));
    }
    const Eigen::Index n = in.swarm.positions_m.rows();
    const auto rows = [&](Eigen::Index count, Eigen::Index columns) {
      return "an array of shape (" + std::to_string(count) + ", " + std::to_string(columns) + ")";
    };
    py::object targets_object = result;
    if (py::isinstance<py::tuple>(result)) {  // (targets, vx, vy): the law's field too
      const py::tuple parts = result.cast<py::tuple>();
      if (parts.size() != 3)
        throw ControllerError("the Python controller returned a tuple of " + std::to_string(parts.size()) + " at " +
                              period() + "; a tuple must be (targets, vx, vy)");
      targets_object = parts[0];
      copyChecked(parts[1], in.grid.ny, in.grid.nx, "vx", "the field vx: " + rows(in.grid.ny, in.grid.nx), period,
                  out.vx_m_per_s.data());
      copyChecked(parts[2], in.grid.ny, in.grid.nx, "vy", "the field vy: " + rows(in.grid.ny, in.grid.nx), period,
                  out.vy_m_per_s.data());
    } else {
      out.vx_m_per_s.setZero();  // a law without a field shows none, not an earlier law's
      out.vy_m_per_s.setZero();
    }
    copyChecked(targets_object, n, 2, "target", "an N x 2 array of velocity targets (N = " + std::to_string(n) + ")",
                period, out.velocity_targets_m_per_s.data());
  }

 private:
  // Copies a rows x columns float array the law returned into out, naming what is wrong: its shape,
  // a complex or non-numeric value, or a non-finite entry.
  template <class Period>
  static void copyChecked(const py::object& value, Eigen::Index rows, Eigen::Index columns, const char* what,
                          const std::string& expected, const Period& period, double* out) {
    RealArray array;
    try {
      array = realArray(value, "the Python controller returned (" + std::string(what) + ")");
    } catch (const swarm::InputError&) {
      throw ControllerError("the Python controller returned complex values (" + std::string(what) + ") at " + period() +
                            "; it must return real numbers: " + expected);
    }
    if (!array || array.ndim() != 2 || array.shape(0) != rows || array.shape(1) != columns)
      throw ControllerError("the Python controller returned " + describe(value) + " (" + what + ") at " + period() +
                            "; it must return " + expected);
    const double* data = array.data();
    for (Eigen::Index i = 0; i < rows * columns; ++i)
      if (!std::isfinite(data[i]))
        throw ControllerError("the Python controller returned a non-finite " + std::string(what) +
                              (columns == 2 ? " for robot " + std::to_string(i / 2) : " in cell " + std::to_string(i)) +
                              " at " + period());
    std::memcpy(out, data, static_cast<std::size_t>(rows * columns) * sizeof(double));
  }

  static std::string describe(const py::object& o) {
    if (py::isinstance<py::array>(o)) {
      const py::array a = o.cast<py::array>();
      std::string shape = "(";
      for (py::ssize_t k = 0; k < a.ndim(); ++k) shape += (k ? ", " : "") + std::to_string(a.shape(k));
      return "an array of shape " + shape + (a.ndim() == 1 ? ",)" : ")");
    }
    return "a " + std::string(py::str(o.get_type().attr("__name__")));
  }

  py::function fn_;
  std::weak_ptr<sc::Simulation> owner_;
  py::dict grid_;
  const std::int64_t& steps_;
};

// Ctrl-C during Simulation.advance: Python's own SIGINT handler only trips a flag that nobody reads
// while the GIL is released, so a control period of seconds would run to its end. While any
// simulation advances, SIGINT also sets the process's stop request (which the long phases poll, as
// the executables' handler does) and is passed on to Python's handler, whose KeyboardInterrupt is
// raised once the period stops. Installed and removed under the GIL, counted across simulations.
struct sigaction g_python_sigint {};
int g_forwarding = 0;

extern "C" void forwardInterrupt(int signal_number) {
  swarm::stopRequest().store(signal_number);
  if (g_python_sigint.sa_handler != SIG_DFL && g_python_sigint.sa_handler != SIG_IGN)
    g_python_sigint.sa_handler(signal_number);
}

class InterruptForwarding {
 public:
  InterruptForwarding() {
    if (g_forwarding++ > 0) return;
    struct sigaction current {};
    ::sigaction(SIGINT, nullptr, &current);
    // Only over a plain handler (Python's): a default or ignored SIGINT stays as it is.
    if (current.sa_handler == SIG_DFL || current.sa_handler == SIG_IGN || (current.sa_flags & SA_SIGINFO) != 0) {
      g_python_sigint = current;
      return;
    }
    g_python_sigint = current;
    struct sigaction forward = current;
    forward.sa_handler = forwardInterrupt;
    ::sigaction(SIGINT, &forward, nullptr);
  }
  ~InterruptForwarding() {
    if (--g_forwarding > 0) return;
    struct sigaction current {};
    ::sigaction(SIGINT, nullptr, &current);
    if (current.sa_handler == forwardInterrupt) ::sigaction(SIGINT, &g_python_sigint, nullptr);
  }
  InterruptForwarding(const InterruptForwarding&) = delete;
  InterruptForwarding& operator=(const InterruptForwarding&) = delete;
};

[[noreturn]] void raiseKeyboardInterrupt() {
  PyErr_SetNone(PyExc_KeyboardInterrupt);
  throw py::error_already_set();
}

class SimulationHandle {
 public:
  explicit SimulationHandle(const ConfigHandle& config) : config_(config.config) { build(); }

  void build() {
    config_.params<sc::OutputParams>().quiet = true;
    evaluation_.reset();  // it reads the old simulation's model
    simulation_ = std::make_shared<sc::Simulation>(config_);
    // The estimator-independent metrics, as a run's recorder keeps them (evaluation-metrics).
    const sc::EvaluationParams& evaluation = config_.params<sc::EvaluationParams>();
    if (evaluation.enabled) evaluation_ = sc::EvaluationMetrics::of(*simulation_, evaluation);
  }

  // Runs `periods` control periods with the GIL released. Ctrl-C is seen after the period in
  // progress, which finishes first, so the simulation stays usable; a period that runs longer (a
  // large swarm) stops within about a second as the executables' do, and the simulation is then
  // marked: its state is not a whole period's, so only reset() makes it advance again.
  void advance(long long periods) {
    const Busy busy(*this, "advance");
    if (periods < 0) throw swarm::InputError("periods = " + std::to_string(periods) + ": allowed >= 0");
    if (!broken_.empty())
      throw std::runtime_error("this Simulation " + broken_ + ": its state is not that of a whole control period; "
                               "reset() it (or make a new one) to advance");
    const InterruptForwarding forwarding;
    for (long long k = 0; k < periods; ++k) {
      bool stopped = false;
      int stop_signal = 0;
      {
        py::gil_scoped_release release;
        try {
          simulation_->advance();
        } catch (const swarm::StopRequested& stop) {
          stopped = true;
          stop_signal = stop.signalNumber();
        }
      }
      if (stopped) {
        broken_ = "was interrupted at t = " + swarm::formatNumber(simulation_->state().time_s) +
                  " s in the middle of a control period";
        swarm::stopRequest().store(0);
        if (PyErr_CheckSignals() != 0) throw py::error_already_set();
        if (stop_signal == SIGINT) raiseKeyboardInterrupt();  // Python's handler already ran (in the law)
        throw std::runtime_error("the control period was stopped by a signal; this Simulation " + broken_);
      }
      swarm::stopRequest().store(0);  // a signal Python handles itself (or ignores) leaves no stop behind
      if (PyErr_CheckSignals() != 0) throw py::error_already_set();
    }
  }

  // One Simulation, one thread at a time: advance releases the GIL, so another Python thread could
  // otherwise step, reset or change it mid-period (which aborted the interpreter). Reads from the
  // advancing thread itself (a Python law looking at the simulation) stay allowed.
  void requireIdle(const char* what, bool changes) const {
    if (busy_ == nullptr) return;
    const bool same_thread = busy_thread_ == std::this_thread::get_id();
    if (!changes && same_thread) return;
    if (same_thread)
      throw std::runtime_error(std::string("Simulation.") + what + ": called from inside " + busy_ +
                               " of this very Simulation (a controller cannot advance, reset or change its own simulation)");
    throw std::runtime_error(std::string("Simulation.") + what + ": this Simulation is busy in " + busy_ +
                             " on another thread; one Simulation is used by one thread at a time (give each thread "
                             "its own, or wait for " + busy_ + " to return)");
  }

  // Marks the simulation busy while an operation that runs the loop (and so maybe a Python law)
  // or changes the state is under way; set and cleared under the GIL.
  class Busy {
   public:
    Busy(SimulationHandle& handle, const char* what) : handle_(handle) {
      handle_.requireIdle(what, true);
      handle_.busy_ = what;
      handle_.busy_thread_ = std::this_thread::get_id();
    }
    ~Busy() { handle_.busy_ = nullptr; }
    Busy(const Busy&) = delete;
    Busy& operator=(const Busy&) = delete;

   private:
    SimulationHandle& handle_;
  };

  void setController(py::object fn) {
    const Busy busy(*this, "set_controller");
    try {
      setLaw(fn);  // a Python law runs once now
    } catch (const swarm::StopRequested&) {
      raiseKeyboardInterrupt();  // Ctrl-C inside it: the previous law stays
    }
    law_ = fn;
  }

  // After a reset: the new simulation gets the law the old one had.
  void reset() {
    const Busy busy(*this, "reset");
    build();
    broken_.clear();
    try {
      if (!law_.is_none()) setLaw(law_);
    } catch (const swarm::StopRequested&) {
      raiseKeyboardInterrupt();
    }
  }

  template <class Matrix>
  py::array view(const Matrix& m) const {
    requireIdle("a state view", false);
    return readOnlyView(m, keeper(simulation_));
  }

 private:
  void setLaw(py::object fn) {
    if (fn.is_none() || py::isinstance<py::str>(fn)) {  // the configured law, or a registered one by name
      sc::ScenarioConfig c = config_;
      if (!fn.is_none()) sc::setParameter(c, "controller", fn.cast<std::string>(), "set_controller");
      std::vector<std::string> warnings;
      sc::BuiltController law =
          sc::buildController(c, c.params<sc::ModelParams>().controller, simulation_->model(), &simulation_->state(), warnings);
      simulation_->setController(std::move(law.controller), law.traits, law.name);
      return;
    }
    if (!PyCallable_Check(fn.ptr())) throw swarm::InputError("set_controller: expected a callable, a law's name or None");
    simulation_->setController(
        std::make_unique<PythonController>(fn.cast<py::function>(), simulation_, grid(), simulation_->state().steps),
        sc::ControllerTraits{}, "python");
  }

 public:
  py::dict grid() const {
    requireIdle("grid", false);
    return gridInfo(simulation_->model().grid);
  }

  py::dict metrics() {  // the metrics.csv row now
    requireIdle("metrics", false);
    const std::vector<std::string> columns = sc::RunRecorder::metricsColumns(*simulation_, evaluation_.get());
    std::vector<double> values(columns.size());
    sc::RunRecorder::metricsValues(*simulation_, evaluation_.get(), values.data());
    py::dict d;
    for (std::size_t k = 0; k < columns.size(); ++k) d[py::str(columns[k])] = values[k];
    d["contacts"] = static_cast<int>(d["contacts"].cast<double>());
    return d;
  }

  py::dict profile() const {
    requireIdle("profile", false);
    const sc::StageProfile& p = simulation_->profile();
    py::dict d;
    d["kde"] = p.kde;
    d["field"] = p.field;
    d["sampling"] = p.sampling;
    d["tracker"] = p.tracker;
    d["physics"] = p.physics;
    d["target"] = p.target;
    d["behaviours"] = p.behaviours;
    d["total"] = p.total;
    d["engine_step"] = simulation_->engineStepSeconds();
    return d;
  }

  py::array render(const std::string& layout, int width, int height) {
    requireIdle("render", false);
    return swarm::python::renderFrame(renderer_, *simulation_, config_, layout, width, height);
  }

  // For reads (views, figures); changes go through change() and Busy, refused while another runs.
  const sc::Simulation& simulation() const {
    requireIdle("a state read", false);
    return *simulation_;
  }
  // A change between periods (set_target, freeze_robot), busy while it runs: set_target recomputes
  // the targets, so a Python law runs in it.
  template <class Change>
  void change(const char* what, Change&& change) {
    const Busy busy(*this, what);
    change(*simulation_);
  }
  sc::ScenarioConfig& config() { return config_; }

 private:
  const char* busy_ = nullptr;  // the operation under way ("advance", ...), null when idle
  std::thread::id busy_thread_;
  std::string broken_;  // why the simulation cannot advance until reset ("" when it can)
  sc::ScenarioConfig config_;
  SimulationPtr simulation_;
  py::object law_ = py::none();  // what set_controller was given last: reset keeps it
  std::unique_ptr<swarm::render::Renderer> renderer_;
  std::unique_ptr<sc::EvaluationMetrics> evaluation_;
};

// The scenario outputs of the executables, written into `out`, with Ctrl-C seen within ~50 ms: the
// run goes on a worker thread, this thread checks for signals, and an interrupt stops the run as
// SIGINT stops an executable (outputs flushed, "interrupted": true), then raises KeyboardInterrupt.
// A law given to sf.run: set on the run's simulation once it is built, viewing its state.
sc::SimulationSetup pythonLawSetup(py::object law) {
  if (law.is_none()) return {};
  if (py::isinstance<py::str>(law)) {
    const std::string name = law.cast<std::string>();
    return [name](const std::shared_ptr<sc::Simulation>&) {
      throw swarm::InputError("run(controller='" + name + "'): give a registered law by its parameter (controller = '" +
                              name + "') and a Python law as a callable");
    };
  }
  if (!PyCallable_Check(law.ptr())) throw swarm::InputError("run(controller=...): expected a callable (or None)");
  auto fn = std::make_shared<py::function>(law.cast<py::function>());
  return [fn](const std::shared_ptr<sc::Simulation>& simulation) {
    py::gil_scoped_acquire gil;
    simulation->setController(
        std::make_unique<PythonController>(*fn, simulation, gridInfo(simulation->model().grid), simulation->state().steps),
        sc::ControllerTraits{}, "python");
  };
}

std::string runScenario(const ConfigHandle& config, const std::string& out, py::object law) {
  sc::ScenarioConfig c = config.config;
  c.params<sc::OutputParams>().out_dir = out;
  c.params<sc::OutputParams>().quiet = true;
  // The configuration already holds its scenario's defaults (Config(scenario=...)); the definition
  // gives its name and its own obstacles.
  sc::ScenarioDefinition definition = sc::builtinScenario(c.scenario);
  definition.defaults.clear();
  const sc::SimulationSetup setup = pythonLawSetup(std::move(law));
  std::atomic<int> stop{0};
  std::exception_ptr error;
  std::mutex mutex;
  std::condition_variable finished;
  bool done = false;
  sc::RunResult result;
  std::thread worker([&] {
    try {
      result = sc::runScenario(definition, c, &stop, {}, setup);
    } catch (...) {
      error = std::current_exception();
    }
    std::lock_guard<std::mutex> lock(mutex);
    done = true;
    finished.notify_all();
  });
  bool interrupted = false;
  for (;;) {
    {
      py::gil_scoped_release release;
      std::unique_lock<std::mutex> lock(mutex);
      if (finished.wait_for(lock, std::chrono::milliseconds(50), [&] { return done; })) break;
    }
    if (!interrupted && PyErr_CheckSignals() != 0) {
      PyErr_Clear();
      interrupted = true;
      stop.store(SIGINT);
      swarm::stopRequest().store(SIGINT);  // long phases (placement, a target, the KDE) poll this one
    }
  }
  worker.join();
  if (interrupted) swarm::stopRequest().store(0);  // the next run from this interpreter starts afresh
  if (error) std::rethrow_exception(error);
  if (interrupted) {
    PyErr_SetNone(PyExc_KeyboardInterrupt);
    throw py::error_already_set();
  }
  return result.output_directory + "/summary.json";
}

}  // namespace

PYBIND11_MODULE(_swarmfield, m) {
  m.doc() = "swarmfield: robot swarms under mean-field feedback control (C++ core; see docs/python.md)";
  static py::exception<sc::NumericalFault> numerical_fault(m, "NumericalFault", PyExc_RuntimeError);
  static py::exception<ControllerError> controller_error(m, "ControllerError", PyExc_RuntimeError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const swarm::InputError& e) {  // messages may quote input: valid UTF-8 with escapes, as Python needs
      PyErr_SetString(PyExc_ValueError, swarm::printableText(e.what()).c_str());
    } catch (const swarm::ContractError& e) {
      PyErr_SetString(PyExc_RuntimeError,
                      ("internal error (a bug, please report it): " + swarm::printableText(e.what())).c_str());
    } catch (const sc::NumericalFault& e) {
      PyErr_SetString(numerical_fault.ptr(), swarm::printableText(e.what()).c_str());
    } catch (const ControllerError& e) {
      PyErr_SetString(controller_error.ptr(), swarm::printableText(e.what()).c_str());
    } catch (const py::builtin_exception&) {
      throw;  // pybind11's own (TypeError, ...): its translator
    } catch (const std::bad_alloc&) {
      throw;  // MemoryError
    } catch (const std::runtime_error& e) {
      PyErr_SetString(PyExc_RuntimeError, swarm::printableText(e.what()).c_str());
    }
  });

  py::class_<ConfigHandle>(m, "_Config")
      .def(py::init<>())
      .def_static("of", &ConfigHandle::of, py::arg("scenario"))
      .def_property_readonly("scenario", [](const ConfigHandle& c) { return c.config.scenario; })
      .def("set", [](ConfigHandle& c, const std::string& key, py::handle value) {
        sc::setParameter(c.config, key, toText(value), "Config");
      })
      .def("get", [](const ConfigHandle& c, const std::string& key) {
        const sc::ParameterSpec* spec = sc::findParameter(key);
        if (spec == nullptr) {
          const std::string hint = sc::suggestParameter(key);
          throw swarm::InputError("Config: unknown parameter '" + key + "'" + (hint.empty() ? "" : " (" + hint + ")"));
        }
        return spec->format(c.config);  // a TOML literal
      })
      .def("read_file", [](ConfigHandle& c, const std::string& path) { sc::applyConfigFile(c.config, path); })
      .def("to_toml", [](const ConfigHandle& c) { return sc::formatConfigToml(c.config); })
      .def("validate", [](const ConfigHandle& c) { return sc::validateConfig(c.config); })
      .def("copy", [](const ConfigHandle& c) { return ConfigHandle{c.config}; });

  py::class_<SimulationHandle>(m, "_Simulation")
      .def(py::init<const ConfigHandle&>())
      .def("advance", &SimulationHandle::advance, py::arg("periods") = 1)
      .def("reset", [](SimulationHandle& s, py::object seed) {
        s.requireIdle("reset", true);
        if (!seed.is_none()) sc::setParameter(s.config(), "seed", toText(seed), "reset");
        s.reset();
      }, py::arg("seed") = py::none())
      .def_property_readonly("time", [](SimulationHandle& s) { return s.simulation().state().time_s; })
      .def_property_readonly("steps", [](SimulationHandle& s) { return s.simulation().state().steps; })
      .def_property_readonly("positions", [](const SimulationHandle& s) { return s.view(s.simulation().state().positions_m); })
      .def_property_readonly("velocities", [](const SimulationHandle& s) { return s.view(s.simulation().state().velocities_m_per_s); })
      .def_property_readonly("velocity_targets", [](const SimulationHandle& s) { return s.view(s.simulation().state().velocity_targets_m_per_s); })
      .def_property_readonly("headings", [](const SimulationHandle& s) -> py::object {
        const auto& h = s.simulation().state().headings_rad;
        if (h.size() == 0) return py::none();
        return s.view(h);
      })
      .def_property_readonly("p_hat", [](const SimulationHandle& s) { return s.view(s.simulation().state().p_hat); })
      .def_property_readonly("p_star", [](const SimulationHandle& s) { return s.view(s.simulation().state().p_star); })
      .def_property_readonly("vx", [](const SimulationHandle& s) { return s.view(s.simulation().state().vx_m_per_s); })
      .def_property_readonly("vy", [](const SimulationHandle& s) { return s.view(s.simulation().state().vy_m_per_s); })
      .def_property_readonly("grid", &SimulationHandle::grid)
      .def_property_readonly("warnings", [](SimulationHandle& s) { return s.simulation().warnings(); })
      .def("metrics", &SimulationHandle::metrics)
      .def("profile", &SimulationHandle::profile)
      .def("positions_hash", [](SimulationHandle& s) { return std::to_string(swarm::hashArray(s.simulation().state().positions_m)); })
      .def("set_target", [](SimulationHandle& s, py::object target) {
        s.requireIdle("set_target", true);
        const RealArray a = realArray(target, "set_target");
        if (!a) throw swarm::InputError("set_target: expected a 2-D array of numbers (ny x nx)");
        if (a.ndim() != 2)
          throw swarm::InputError("set_target: expected a 2-D array (ny x nx), got " + std::to_string(a.ndim()) + " dimensions");
        swarm::GridField raw(a.shape(0), a.shape(1));
        std::memcpy(raw.data(), a.data(), static_cast<std::size_t>(raw.size()) * sizeof(double));
        s.change("set_target", [&](sc::Simulation& simulation) { simulation.setTarget(raw, "set_target"); });
      })
      .def("freeze_robot", [](SimulationHandle& s, int index) {
        s.change("freeze_robot", [&](sc::Simulation& simulation) { simulation.freezeRobot(index); });
      })
      .def("set_controller", &SimulationHandle::setController)
      .def("render", &SimulationHandle::render, py::arg("layout"), py::arg("width"), py::arg("height"));

  m.def("_run", &runScenario, py::arg("config"), py::arg("out"), py::arg("law") = py::none());
  m.def("_canonical", [](const std::string& key) {
    const sc::ParameterSpec* spec = sc::findParameter(key);
    if (spec == nullptr) {
      const std::string hint = sc::suggestParameter(key);
      throw swarm::InputError("Config: unknown parameter '" + key + "'" + (hint.empty() ? "" : " (" + hint + ")"));
    }
    return spec->name;
  });
  m.def("_scenarios", [] {
    py::list out;
    for (const sc::ScenarioDefinition& d : sc::builtinScenarios()) out.append(py::make_tuple(d.name, d.description));
    return out;
  });
  m.def("_parts", [] {
    const auto& r = sc::PartRegistry::instance();
    py::dict d;
    const auto names = [](const auto& registrations) {
      py::list out;
      for (const auto& x : registrations) out.append(py::make_tuple(x.name, x.description));
      return out;
    };
    d["plant"] = names(r.plants());
    d["estimator"] = names(r.estimators());
    d["controller"] = names(r.controllers());
    d["target"] = names(r.targetSchedules());
    d["behaviour"] = names(r.behaviours());
    return d;
  });
  m.def("_parameters", [] {
    py::list out;
    const sc::ScenarioConfig defaults;
    for (const sc::ParameterSpec* spec : sc::parameterSpecs()) out.append(swarm::python::parameterRow(*spec, defaults));
    return out;
  });
  m.def("_optimal_assignment", [](py::array_t<double, py::array::c_style | py::array::forcecast> robots,
                                  py::array_t<double, py::array::c_style | py::array::forcecast> goals, double width_m,
                                  double height_m) {
    const auto points = [](const py::array_t<double, py::array::c_style | py::array::forcecast>& a, const char* what) {
      if (a.ndim() != 2 || a.shape(1) != 2)
        throw swarm::InputError(std::string("optimal_assignment: ") + what + " must be an N x 2 array of positions in m");
      swarm::PointArray out(a.shape(0), 2);
      std::memcpy(out.data(), a.data(), static_cast<std::size_t>(out.size()) * sizeof(double));
      return out;
    };
    const swarm::PointArray x = points(robots, "robots"), g = points(goals, "goals");
    std::vector<int> goal_of_robot;
    swarm::control::AssignmentResult result;
    {
      py::gil_scoped_release release;
      swarm::control::OptimalAssignment solver(width_m, height_m);
      result = solver.solve(x, g, goal_of_robot);
    }
    py::array_t<std::int64_t> assignment(static_cast<py::ssize_t>(goal_of_robot.size()));
    for (std::size_t i = 0; i < goal_of_robot.size(); ++i) assignment.mutable_at(static_cast<py::ssize_t>(i)) = goal_of_robot[i];
    return py::make_tuple(assignment, result.cost_m2, result.optimality_gap_bound_m2);
  });
  swarm::python::bindLearning(m);
  swarm::python::bindPlots(m);
  m.def("_positions_hash", [](py::object positions) {
    const RealArray a = realArray(positions, "positions_hash");
    if (!a) throw swarm::InputError("positions_hash: expected an array of numbers");
    return std::to_string(swarm::hashBytes(a.data(), static_cast<std::size_t>(a.size()) * sizeof(double)));
  });
}

// The parts of one control period, each behind a small interface and chosen by name
// (registry.hpp). The tick (Simulation::advance) reads as their data flow:
//
//   Plant::step(velocity targets)          -> positions, velocities, forces   (Tracker, Physics)
//   Behaviour::afterPhysics                -> failures, stuck counts           (Behaviours)
//   TargetSchedule::update(t)              -> p_star(t)                        (Target)
//   DensityEstimator::estimate(positions)  -> p_hat (and each robot's own)     (Kde)
//   Controller::compute(p_hat, p_star)     -> field, velocity targets          (Field, Sampling)
//   speed limit, Behaviour::afterControl   -> the targets the plant follows    (Sampling)
//
// Invariants for every part (docs/extending.md): SI units with the unit in the name; buffers are
// allocated at construction, never per period; randomness comes from the seed the factory hands
// out, and a result never depends on the thread count; bad parameters throw InputError from the
// build function, broken internal contracts ContractError. A part's virtual calls are made once
// per period (or per substep), never per robot. A part's traits (what it needs and gives) are
// declared on its registration (registry.hpp), so the factory checks the pairing before building.
#pragma once

#include <swarm/common/swarm_state.hpp>
#include <swarm/control/comm_graph.hpp>
#include <swarm/control/cosine_basis.hpp>
#include <swarm/control/grid.hpp>
#include <swarm/engine/world.hpp>

#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace swarm::control {
class KernelDensityEstimator;
}

namespace swarm::scenario {

struct SimulationModel;
struct SimulationState;
class JsonObject;

// The stages of one control period, for the profile, the numerical guards and test hooks.
enum class Stage { Kde, Field, Sampling, Tracker, Physics, Target, Behaviours };
const char* stageName(Stage stage);

// Handed to the parts during a period: marks the end of each stage they run.
class StageTimer {
 public:
  virtual ~StageTimer() = default;
  // The stage's outputs are complete: the time since the last mark is booked to it and its
  // numerical guard runs (a non-finite value throws NumericalFault naming the step and index).
  virtual void finished(Stage stage) = 0;
  // Books the time since the last mark to the stage without the guard (a substep of a stage
  // that is checked once per period).
  virtual void elapsed(Stage stage) = 0;
};

// What any part may add to the outputs: its own metrics.csv columns (after the common ones) with
// their values at a sample, and its own summary.json keys.
struct RunHistory;
class PartOutputs {
 public:
  virtual ~PartOutputs() = default;
  virtual std::vector<std::string> metricColumns() const { return {}; }
  virtual void metricValues(double* /*one_per_column*/) const {}
  virtual void writeSummary(JsonObject& /*summary*/, const RunHistory& /*history*/) const {}
};

// What a run has sampled so far (for summaries computed from the error curve).
struct RunHistory {
  const std::vector<double>& times_s;
  const std::vector<double>& l2_error;
};

// --- plants: robot dynamics, with their low-level tracker and actuator noise inside -----------

// The stream tag of the plants' actuator noise (seed ^ tag; one plant per run, so they share it).
inline constexpr std::uint64_t kActuatorNoiseStream = 0x6e6f697365ull;

class Plant : public PartOutputs {
 public:
  // Holds the velocity targets (N x 2, m/s) for one control period of dt_s and advances the robots
  // with the plant's own tracker and noise. Writes positions, velocities and forces (and headings).
  // Marks Stage::Tracker where it has a tracker and finishes with Stage::Physics.
  virtual void step(const PointArray& velocity_targets_m_per_s, double dt_s, SwarmState& state,
                    StageTimer& timer) = 0;
  // A failed robot stops where it stands, for good (where robots are bodies: a static obstacle).
  virtual void freezeRobot(int index) = 0;
  // Touching pairs and the deepest overlap of the current state (zeros for point robots).
  virtual engine::ContactStats contacts() const { return {}; }
  // The fastest target the plant follows safely, and why; the loop caps max-speed there with a warning.
  virtual double maxCommandSpeed_m_per_s() const { return std::numeric_limits<double>::infinity(); }
  virtual std::string maxCommandSpeedReason() const { return ""; }
  // Wall time inside the physics engine's own step since construction (0 without one): the
  // baseline the loop's overhead is measured against.
  virtual double engineStepSeconds() const { return 0.0; }
};

// --- density estimators: the swarm -> p_hat on the grid --------------------------------------

struct EstimatorInput {
  const SwarmState& swarm;
  const std::vector<unsigned char>* counted;  // robots the estimate counts (nonzero); null = every robot
  double time_s;
  // The field the robots followed in the period that just ended (m/s on the grid; zero for a law
  // without one, and at t = 0), and that period: a model-based estimator predicts with them.
  const GridField* vx_m_per_s = nullptr;
  const GridField* vy_m_per_s = nullptr;
  double dt_s = 0.0;
};

// Each robot's own estimate, for distributed estimators: row i holds robot i's density as Neumann
// cosine coefficients (control/cosine_basis.hpp); divided by its constant mode times W H it has mass
// 1. Empty (no basis) for central estimators.
struct LocalEstimates {
  const control::CosineBasis* basis = nullptr;
  control::CoefficientMatrix coefficients;  // N x (basis->size() or more: trailing columns are zero)
  bool empty() const { return basis == nullptr; }
};

struct EstimatorOutput {
  GridField& p_hat;        // ny x nx of the model grid, 1/m^2
  LocalEstimates& local;   // filled by distributed estimators only
};

struct EstimatorTraits {
  bool local_estimates = false;             // fills EstimatorOutput::local
  bool central_for_evaluation_only = false; // p_hat is the simulator's yardstick, not what robots know
};

class DensityEstimator : public PartOutputs {
 public:
  // Who heard whom in the last estimate, for drawing (distributed estimators; null otherwise).
  virtual const control::CommGraph* communicationGraph() const { return nullptr; }
  // The central KDE whose last estimate is p_hat, where this estimator is one (null otherwise): the
  // evaluation metrics reuse its bins for their reference estimate.
  virtual const control::KernelDensityEstimator* centralKde() const { return nullptr; }
  // Writes p_hat: mass 1 over the arena, finite, > 0 everywhere (what keeps the paper's law
  // finite); a distributed estimator also each robot's own estimate.
  virtual void estimate(const EstimatorInput& input, EstimatorOutput& output) = 0;
};

// --- controllers: state + estimate + target -> velocity targets ------------------------------

// What a robot running a law must know; the loop hands a law nothing more than its knowledge says
// (the benchmark's "needs" column). A law that reads nothing but a sensor gets no positions and no
// estimate at all: its ControlInput's swarm and p_hat are empty and sensed_p_star holds p* at each robot.
enum class RobotKnowledge {
  Nothing,          // open loop
  LocalSensor,      // only p* sensed where the robot stands: no position, no estimate, no communication
  OwnPosition,      // its own position (and the target)
  CentralEstimate,  // the supervisor's estimate p_hat, or a field broadcast from it
  OwnEstimate,      // its own estimate, from its neighbours (a distributed estimator)
  AllPositions,     // a supervisor that sees every robot's position (and plans for all of them)
};
const char* knowledgeName(RobotKnowledge knowledge);

struct ControlInput {
  const control::Grid& grid;
  const SwarmState& swarm;
  const GridField& p_hat;
  const LocalEstimates& local;  // each robot's own estimate (distributed estimators), else empty
  const GridField& p_star;
  double time_s;
  double sigma_m2_per_s;       // the model's diffusion (the paper's law compensates for it)
  double speed_limit_m_per_s;  // max-speed, capped by the plant (inf = none)
  // Per robot, 0 once it stopped responding (a failure); null: every robot responds. A law that
  // plans (an assignment) leaves them out; their targets are zeroed after it anyway.
  const std::vector<unsigned char>* responsive = nullptr;
  // Per robot, p* where it stands (1/m^2): set for laws whose knowledge is LocalSensor only.
  const ScalarArray* sensed_p_star = nullptr;
  int robots = 0;              // N: the rows every law writes (the swarm's arrays may be empty)
};

struct ControlOutput {
  PointArray& velocity_targets_m_per_s;  // N x 2, every row written
  GridField& vx_m_per_s;                 // the law's field on the grid, for laws that have one
  GridField& vy_m_per_s;
  // Left empty, the loop limits the targets to the speed limit afterwards (control::limitSpeeds). A
  // law that limits them itself in the same pass (as the feedback law's sampler does, saving a pass
  // over N x 2 targets) sets it to the number of robots it limited.
  std::optional<int> limited_count;
};

struct ControllerTraits {
  RobotKnowledge knowledge = RobotKnowledge::CentralEstimate;
  // Reads the robots' own estimates where the estimator makes them, and otherwise what knowledge
  // says (CentralEstimate: p_hat; AllPositions: the positions).
  bool either_estimate = false;
  bool needs_headings = false;  // refused on a plant without headings
};
// One line for reports: what a robot running the law knows on an estimator that makes (or does not
// make) each robot's own estimate: knowledgeName, and "; steers by headings" where it applies.
std::string controllerKnowledgeText(const ControllerTraits& traits, bool local_estimates);

class Controller : public PartOutputs {
 public:
  // Writes every robot's velocity target. A law with a grid field writes it first and marks
  // Stage::Field. Reads what the estimator produced; never the plant.
  virtual void compute(const ControlInput& input, ControlOutput& output, StageTimer& timer) = 0;
};

// --- target schedules: p_star(t) --------------------------------------------------------------

class TargetSchedule : public PartOutputs {
 public:
  // The target at t = 0 as specified (before any packing cap).
  virtual const GridField& initialTarget() const = 0;
  // From now on every target is capped at cap_per_m2 (--feasible-target).
  virtual void capAt(double cap_per_m2) = 0;
  // Writes p_star(t) (ny x nx, preallocated) once per period; may leave it unchanged. A target
  // computed anew each period is finished in place with control::finishTargetInPlace (floor, mask,
  // mass 1), which allocates nothing.
  virtual void update(double time_s, GridField& p_star) = 0;
  // Times at which the target jumps (relay switches), or changes course (the knots of an
  // interpolated sequence), for plots.
  virtual std::vector<double> switchTimes() const { return {}; }
  // What those times are, in the plots' legend ("target <kind>"): "switch", or "knot" where the
  // target moves continuously through them.
  virtual std::string switchKind() const { return "switch"; }
};

// --- behaviours: per-period hooks, as ARGoS loop functions -----------------------------------

struct BehaviourContext {
  const SimulationModel& model;
  SimulationState& state;
  Plant& plant;
};

class Behaviour : public PartOutputs {
 public:
  // After the plant moved the robots and the clock advanced (and once at t = 0).
  virtual void afterPhysics(BehaviourContext& /*context*/) {}
  // After the controller and the speed limit wrote the targets, before the plant follows them.
  virtual void afterControl(BehaviourContext& /*context*/) {}
};

}  // namespace swarm::scenario

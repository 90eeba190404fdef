#include <swarm/scenario/simulation.hpp>

#include "internal.hpp"

#include <swarm/scenario/factory.hpp>

#include <swarm/common/format.hpp>
#include <swarm/common/parallel.hpp>
#include <swarm/common/stop.hpp>
#include <swarm/control/feedback_field.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>

namespace swarm::scenario {
namespace {

using Clock = std::chrono::steady_clock;

double secondsBetween(Clock::time_point from, Clock::time_point to) {
  return std::chrono::duration<double>(to - from).count();
}

// First row of a matrix holding a non-finite value, or -1. x * 0 is 0 for finite x and NaN for
// NaN or infinity, and Eigen's packet sum scans at memory speed: allFinite() is an element-wise
// loop that cost ~3 ms a period at 1M robots.
// Large arrays are scanned in fixed chunks on the pool.
template <class Matrix>
Eigen::Index firstNonFiniteRow(const Matrix& m) {
  constexpr int kMaxChunks = 64;
  const int chunks = chunkCount(m.rows(), 65536, kMaxChunks);
  char finite[kMaxChunks] = {};
  defaultThreadPool().run(chunks, [&](int c) {
    const Eigen::Index begin = m.rows() * c / chunks, end = m.rows() * (c + 1) / chunks;
    finite[c] = std::isfinite((m.middleRows(begin, end - begin).array() * 0.0).sum()) ? 1 : 0;
  });
  if (std::all_of(finite, finite + chunks, [](char f) { return f != 0; })) return -1;
  for (Eigen::Index r = 0; r < m.rows(); ++r)
    if (!m.row(r).allFinite()) return r;
  return -1;
}

}  // namespace

const char* knowledgeName(RobotKnowledge knowledge) {
  switch (knowledge) {
    case RobotKnowledge::Nothing: return "nothing";
    case RobotKnowledge::LocalSensor: return "local sensor (p* where it stands)";
    case RobotKnowledge::OwnPosition: return "own position";
    case RobotKnowledge::CentralEstimate: return "central estimate";
    case RobotKnowledge::OwnEstimate: return "own estimate from neighbours";
    case RobotKnowledge::AllPositions: return "every position (supervisor)";
  }
  return "?";
}

std::string controllerKnowledgeText(const ControllerTraits& traits, bool local_estimates) {
  std::string text =
      knowledgeName(local_estimates && traits.either_estimate ? RobotKnowledge::OwnEstimate : traits.knowledge);
  if (traits.needs_headings) text += "; steers by headings";
  return text;
}

const char* stageName(Stage stage) {
  switch (stage) {
    case Stage::Kde: return "density estimate";
    case Stage::Field: return "feedback field";
    case Stage::Sampling: return "velocity targets";
    case Stage::Tracker: return "PD tracker forces";
    case Stage::Physics: return "physics";
    case Stage::Target: return "target";
    case Stage::Behaviours: return "behaviours";
  }
  return "?";
}

double& StageProfile::of(Stage stage) {
  switch (stage) {
    case Stage::Kde: return kde;
    case Stage::Field: return field;
    case Stage::Sampling: return sampling;
    case Stage::Tracker: return tracker;
    case Stage::Physics: return physics;
    case Stage::Target: return target;
    case Stage::Behaviours: return behaviours;
  }
  return total;
}

// The stage clock of one period: books the time between marks to the stages and runs their guards
// (the guard's own time is not booked).
class Simulation::Timer final : public StageTimer {
 public:
  explicit Timer(Simulation& simulation) : simulation_(simulation), mark_(Clock::now()) {}
  void finished(Stage stage) override {
    elapsed(stage);
    simulation_.guard(stage);
    mark_ = Clock::now();
  }
  void elapsed(Stage stage) override {
    const auto now = Clock::now();
    simulation_.profile_.of(stage) += secondsBetween(mark_, now);
    mark_ = now;
  }

 private:
  Simulation& simulation_;
  Clock::time_point mark_;
};

void Simulation::guard(Stage stage) {
  if (stage_hook_) stage_hook_(stage, state_);
  const SimulationState& s = state_;
  auto fail = [&](const std::string& what, Eigen::Index index, const char* unit) {
    throw NumericalFault("non-finite " + what + " at step " + std::to_string(s.steps) + " (t = " +
                         std::to_string(s.time_s) + " s), stage '" + stageName(stage) + "', " + unit + " " +
                         std::to_string(index));
  };
  switch (stage) {
    case Stage::Kde:
      if (auto row = firstNonFiniteRow(s.p_hat); row >= 0) fail("density estimate", row, "grid row");
      break;
    case Stage::Field:
      if (auto row = firstNonFiniteRow(s.vx_m_per_s); row >= 0) fail("field vx", row, "grid row");
      if (auto row = firstNonFiniteRow(s.vy_m_per_s); row >= 0) fail("field vy", row, "grid row");
      break;
    case Stage::Sampling:
      if (auto r = firstNonFiniteRow(s.velocity_targets_m_per_s); r >= 0) fail("velocity target", r, "robot");
      break;
    case Stage::Tracker:
      if (auto r = firstNonFiniteRow(s.forces_N); r >= 0) fail("force", r, "robot");
      break;
    case Stage::Physics:
      if (auto r = firstNonFiniteRow(s.positions_m); r >= 0) fail("position", r, "robot");
      // Point robots move with their velocity targets, which the sampling guard has checked.
      if (!model_->plant_traits.velocities_are_commands)
        if (auto r = firstNonFiniteRow(s.velocities_m_per_s); r >= 0) fail("velocity", r, "robot");
      if (s.headings_rad.size() > 0)
        if (auto r = firstNonFiniteRow(s.headings_rad); r >= 0) fail("heading", r, "robot");
      break;
    case Stage::Target:
    case Stage::Behaviours:
      break;
  }
}

Simulation::Simulation(const ScenarioConfig& config, std::vector<engine::Obstacle> extra_obstacles) {
  SimulationParts parts = buildSimulationParts(config, std::move(extra_obstacles));
  model_ = std::move(parts.model);
  plant_ = std::move(parts.plant);
  estimator_ = std::move(parts.estimator);
  estimator_traits_ = parts.estimator_traits;
  controller_ = std::move(parts.controller);
  controller_traits_ = parts.controller_traits;
  controller_name_ = model_->parts.controller;
  target_ = std::move(parts.target);
  behaviours_ = std::move(parts.behaviours);
  warnings_ = std::move(parts.warnings);

  const SimulationModel& m = *model_;
  const int n = m.robots;
  SimulationState& s = state_;
  static_cast<SwarmState&>(s) = std::move(parts.initial);
  s.velocity_targets_m_per_s = PointArray::Zero(n, 2);
  s.p_hat = m.grid.zeros();
  s.vx_m_per_s = m.grid.zeros();
  s.vy_m_per_s = m.grid.zeros();
  s.p_star = m.p_star;
  s.responsive.assign(static_cast<std::size_t>(n), 1);
  s.counted.assign(static_cast<std::size_t>(n), 1);

  Timer timer(*this);
  BehaviourContext context{m, s, *plant_};
  for (auto& behaviour : behaviours_) behaviour->afterPhysics(context);
  updateControl(timer);
  profile_ = StageProfile{};  // the profile covers control periods only
}

Simulation::~Simulation() = default;

std::vector<const PartOutputs*> Simulation::outputParts() const {
  std::vector<const PartOutputs*> parts{estimator_.get(), controller_.get(), plant_.get(), target_.get()};
  for (const auto& b : behaviours_) parts.push_back(b.get());
  return parts;
}

double Simulation::engineStepSeconds() const { return plant_->engineStepSeconds(); }

engine::ContactStats Simulation::contacts() const { return plant_->contacts(); }

void Simulation::advance() {
  const auto period_start = Clock::now();
  Timer timer(*this);
  SimulationState& s = state_;
  plant_->step(s.velocity_targets_m_per_s, model_->dt_s, s, timer);
  s.time_s = static_cast<double>(++s.steps) * model_->dt_s;
  BehaviourContext context{*model_, s, *plant_};
  for (auto& behaviour : behaviours_) behaviour->afterPhysics(context);
  timer.elapsed(Stage::Behaviours);
  target_->update(s.time_s, s.p_star);
  timer.elapsed(Stage::Target);
  updateControl(timer);
  profile_.total += secondsBetween(period_start, Clock::now());
}

void Simulation::updateControl(Timer& timer) {
  const SimulationModel& m = *model_;
  SimulationState& s = state_;
  EstimatorOutput estimate{s.p_hat, s.local_estimates};
  estimator_->estimate(
      EstimatorInput{s, s.all_counted ? nullptr : &s.counted, s.time_s, &s.vx_m_per_s, &s.vy_m_per_s, m.dt_s}, estimate);
  s.l2_error = control::l2Distance(m.grid, s.p_hat, s.p_star);
  s.mass = control::integrate(m.grid, s.p_hat);
  if (!s.all_counted && !estimate_empty_warned_ &&
      std::none_of(s.counted.begin(), s.counted.end(), [](unsigned char c) { return c != 0; })) {
    estimate_empty_warned_ = true;  // once; allocates only then
    warnings_.push_back("no robot is left in the density estimate from t = " + formatNumber(s.time_s) +
                        " s (every robot left it, e.g. fail-mode vanish with fail-fraction 1): p_hat is then the "
                        "uniform density 1 / area, a placeholder without information; its mass (1) and l2_error "
                        "describe that placeholder, not the swarm, and the controller acts on it");
  }
  if (!(s.mass > 0.5 && s.mass < 2.0) && !estimate_mass_warned_) {  // once; allocates only then
    estimate_mass_warned_ = true;
    warnings_.push_back("the density estimate's mass is " + formatNumber(s.mass) + " at t = " + formatNumber(s.time_s) +
                        " s instead of 1: it has lost the swarm (a bandwidth too small for the grid cells?)");
  }
  timer.finished(Stage::Kde);
  computeTargets(timer);
}

void Simulation::computeTargets(Timer& timer) {
  const SimulationModel& m = *model_;
  SimulationState& s = state_;

  const bool sensor_only = controller_traits_.knowledge == RobotKnowledge::LocalSensor;
  if (sensor_only) {  // p* where each robot stands, and nothing else of the world
    if (s.sensed_p_star_per_m2.size() != m.robots) s.sensed_p_star_per_m2.resize(m.robots);  // once per law
    for (int i = 0; i < m.robots; ++i)
      s.sensed_p_star_per_m2(i) = control::sampleBilinear(m.grid, s.p_star, s.positions_m(i, 0), s.positions_m(i, 1));
  }
  const ControlInput input{m.grid,
                           sensor_only ? blind_swarm_ : static_cast<const SwarmState&>(s),
                           sensor_only ? no_estimate_ : s.p_hat,
                           sensor_only ? no_local_ : s.local_estimates,
                           s.p_star,
                           s.time_s,
                           m.sigma_m2_per_s,
                           m.speed_limit_m_per_s,
                           &s.responsive,
                           sensor_only ? &s.sensed_p_star_per_m2 : nullptr,
                           m.robots};
  ControlOutput output{s.velocity_targets_m_per_s, s.vx_m_per_s, s.vy_m_per_s, std::nullopt};
  controller_->compute(input, output, timer);
  s.limited_count = output.limited_count ? *output.limited_count
                                         : control::limitSpeeds(s.velocity_targets_m_per_s, m.speed_limit_m_per_s);
  BehaviourContext context{m, s, *plant_};
  for (auto& behaviour : behaviours_) behaviour->afterControl(context);
  for (const int i : frozen_) s.velocity_targets_m_per_s.row(i).setZero();  // frozen by freezeRobot
  timer.finished(Stage::Sampling);
}

void Simulation::setTarget(const GridField& raw, const std::string& what) {
  const SimulationModel& m = *model_;
  GridField target = control::makeTargetFromArray(raw, what, m.grid, m.obstacle_mask, m.targetOptions());
  target_ = std::make_unique<FixedTarget>(std::move(target));
  target_->update(state_.time_s, state_.p_star);
  state_.l2_error = control::l2Distance(m.grid, state_.p_hat, state_.p_star);
  recomputeTargets();
}

void Simulation::recomputeTargets() {
  const StageProfile kept = profile_;  // guarded, but not profiled: the profile covers control periods only
  Timer timer(*this);
  try {
    computeTargets(timer);
  } catch (...) {
    profile_ = kept;
    throw;
  }
  profile_ = kept;
}

void Simulation::freezeRobot(int index) {
  if (index < 0 || index >= model_->robots)
    throw InputError("freeze robot " + std::to_string(index) + ": allowed 0 to " + std::to_string(model_->robots - 1));
  plant_->freezeRobot(index);
  state_.responsive[static_cast<std::size_t>(index)] = 0;
  state_.velocities_m_per_s.row(index).setZero();
  state_.velocity_targets_m_per_s.row(index).setZero();
  frozen_.push_back(index);
}

void Simulation::setController(std::unique_ptr<Controller> controller, const ControllerTraits& traits, std::string name) {
  if (!controller) throw ContractError("setController: null controller");
  checkControllerFits(traits, name, estimator_traits_, model_->parts.estimator, model_->plant_traits, model_->parts.plant);
  // The new law computes the current targets at once from a zero field (a law without one leaves it
  // so); if it fails, the previous law stays with its field and targets, so the simulation remains
  // usable after a bad law is refused.
  const GridField vx = state_.vx_m_per_s, vy = state_.vy_m_per_s;
  ControllerTraits previous_traits = traits;
  std::swap(controller_, controller);
  std::swap(controller_name_, name);
  std::swap(controller_traits_, previous_traits);
  try {
    state_.vx_m_per_s.setZero();
    state_.vy_m_per_s.setZero();
    recomputeTargets();
  } catch (...) {
    std::swap(controller_, controller);
    std::swap(controller_name_, name);
    std::swap(controller_traits_, previous_traits);
    state_.vx_m_per_s = vx;
    state_.vy_m_per_s = vy;
    recomputeTargets();
    throw;
  }
}

}  // namespace swarm::scenario

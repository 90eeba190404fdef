// The closed loop. SimulationModel (model.hpp) is the validated, immutable description of a run;
// SimulationState holds everything that changes, allocated once at construction. The parts that
// do the work (plant, estimator, controller, target schedule, behaviours; parts.hpp) are built by
// name by the factory (factory.cpp), which resolves the configuration into the model and hands each
// part its own section. One control period (advance) reads as their data flow:
//   plant: velocity targets -> positions -> behaviours -> p_star(t) -> estimator: p_hat, l2_error
//   -> controller: field, velocity targets -> speed limit -> behaviours
// so the state is always consistent: p_hat, the field and the targets belong to the current positions.
#pragma once

#include <swarm/common/swarm_state.hpp>
#include <swarm/control/grid.hpp>
#include <swarm/control/packing.hpp>
#include <swarm/control/target.hpp>
#include <swarm/engine/placement.hpp>
#include <swarm/engine/world.hpp>
#include <swarm/scenario/config.hpp>
#include <swarm/scenario/model.hpp>
#include <swarm/scenario/parts.hpp>

#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace swarm::scenario {

// Thrown when a NaN or inf appears: names the step, the stage and the robot (or grid cell).
class NumericalFault : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Seconds spent per stage, accumulated over the run (like Box2D's b2Profile).
struct StageProfile {
  double kde = 0, field = 0, sampling = 0, tracker = 0, physics = 0, target = 0, behaviours = 0, total = 0;
  double& of(Stage stage);
};

struct SimulationState : SwarmState {
  double time_s = 0.0;
  std::int64_t steps = 0;                 // control periods done
  PointArray velocity_targets_m_per_s;    // what the plant follows next (limited to the speed limit)
  GridField p_hat;                        // estimate of the current positions (m^-2)
  LocalEstimates local_estimates;         // each robot's own (distributed estimators), else empty
  GridField vx_m_per_s, vy_m_per_s;       // the controller's field of the current p_hat (0 for laws without one)
  GridField p_star;                       // the current target (m^-2), preallocated
  int limited_count = 0;                  // robots whose current target is speed-limited
  double l2_error = 0.0;                  // ||p_hat - p_star||_L2
  double mass = 0.0;                      // integral of p_hat over the arena
  std::vector<unsigned char> responsive;  // per robot, 0 once it stopped responding (a failure)
  std::vector<unsigned char> counted;     // per robot, 0 = left out of the estimate
  bool all_counted = true;                // counted is all ones (the estimator gets no mask)
  ScalarArray sensed_p_star_per_m2;       // per robot, p* where it stands: for a law that senses only that
};

class Simulation {
 public:
  // Validates the configuration (throws InputError), builds the parts, places the robots. The
  // obstacles are the configuration's (obstacles.hpp) and, added to them, `extra_obstacles`.
  explicit Simulation(const ScenarioConfig& config, std::vector<engine::Obstacle> extra_obstacles = {});
  ~Simulation();
  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;

  void advance();  // one control period

  // Changing a run between periods (Python, custom mains). Each leaves the state consistent: the
  // targets are recomputed for the new situation at once (the estimate is kept: an estimator may
  // hold state, so it runs once a period only).
  // A target given as an array (ny x nx, row 0 = smallest y), checked and processed like every target
  // (InputError naming the problem); it stays until the next call (a relay or moving blob stops).
  void setTarget(const GridField& raw, const std::string& what = "target array");
  // Robot `index` stops responding for good, as a failure does (InputError if out of range).
  void freezeRobot(int index);
  // Another law from now on (a Python controller, a built-in by name: buildController in
  // factory.hpp), with its traits; the factory's pairing rules apply. The field starts from zero (a
  // law without one leaves it so). If the new law throws on its first computation, the previous one
  // stays.
  void setController(std::unique_ptr<Controller> controller, const ControllerTraits& traits, std::string name);
  // The controller's targets computed anew for the current state (speed limit, behaviours, guards),
  // for a law whose commands are written from outside between periods (a learning environment's
  // actions: scenarios/learning). Not profiled: the profile covers control periods only.
  void recomputeTargets();

  const SimulationModel& model() const { return *model_; }
  const SimulationState& state() const { return state_; }
  const StageProfile& profile() const { return profile_; }
  // Seconds inside the plant's physics engine (b2World::Step for the Box2D plants), 0 for point
  // robots: the baseline that the loop's overhead is measured against.
  double engineStepSeconds() const;
  engine::ContactStats contacts() const;  // of the current state (computed when asked)
  const std::vector<std::string>& warnings() const { return warnings_; }

  const Plant& plant() const { return *plant_; }
  const TargetSchedule& targetSchedule() const { return *target_; }
  const DensityEstimator& estimator() const { return *estimator_; }
  const EstimatorTraits& estimatorTraits() const { return estimator_traits_; }
  const Controller& controller() const { return *controller_; }
  const std::string& controllerName() const { return controller_name_; }
  const ControllerTraits& controllerTraits() const { return controller_traits_; }
  // Every part that may write outputs, in the order of their metrics columns and summary keys.
  std::vector<const PartOutputs*> outputParts() const;
  const std::vector<std::unique_ptr<Behaviour>>& behaviours() const { return behaviours_; }
  // The behaviour of type B, or null when it is not part of this run.
  template <class B>
  const B* behaviour() const {
    for (const auto& b : behaviours_)
      if (const auto* found = dynamic_cast<const B*>(b.get())) return found;
    return nullptr;
  }

  // Test hook, called after every guarded stage with the mutable state (fault injection). Empty in real runs.
  using StageHook = std::function<void(Stage, SimulationState&)>;
  void setStageHookForTesting(StageHook hook) { stage_hook_ = std::move(hook); }

 private:
  class Timer;
  void updateControl(Timer& timer);  // positions -> p_hat -> field -> velocity targets
  void computeTargets(Timer& timer);  // p_hat, p_star -> field -> velocity targets
  void guard(Stage stage);           // stops the run at the first non-finite value the stage produced

  std::unique_ptr<SimulationModel> model_;
  SimulationState state_;
  StageProfile profile_;
  std::vector<std::string> warnings_;
  bool estimate_mass_warned_ = false;
  bool estimate_empty_warned_ = false;
  StageHook stage_hook_;
  std::unique_ptr<Plant> plant_;
  std::unique_ptr<DensityEstimator> estimator_;
  std::unique_ptr<Controller> controller_;
  EstimatorTraits estimator_traits_;
  ControllerTraits controller_traits_;
  std::string controller_name_;
  std::unique_ptr<TargetSchedule> target_;
  std::vector<std::unique_ptr<Behaviour>> behaviours_;
  std::vector<int> frozen_;  // robots stopped by freezeRobot
  // What a law that knows only its sensor is handed in place of the swarm and the estimate.
  SwarmState blind_swarm_;
  GridField no_estimate_;
  LocalEstimates no_local_;
};

// A target schedule that holds one processed target (Simulation::setTarget).
class FixedTarget final : public TargetSchedule {
 public:
  explicit FixedTarget(GridField target) : target_(std::move(target)) {}
  const GridField& initialTarget() const override { return target_; }
  void capAt(double /*cap_per_m2*/) override {}
  void update(double /*time_s*/, GridField& p_star) override { p_star = target_; }  // same size: no allocation

 private:
  GridField target_;
};

}  // namespace swarm::scenario

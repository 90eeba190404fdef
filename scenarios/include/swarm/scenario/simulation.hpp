// The closed loop. SimulationModel is the validated, immutable description of a run;
// SimulationState holds everything that changes, allocated once at construction.
// One control period (advance) reads as the data flow:
//   velocity targets -> per substep: PD trackers -> forces (+ engine-side actuator noise) -> Box2D step
//   -> positions -> p_hat (KDE), l2_error -> feedback field -> velocity targets for the next period
// so the state is always consistent: p_hat, the field and the targets belong to the current positions.
#pragma once

#include <swarm/common/rng.hpp>
#include <swarm/control/feedback_field.hpp>
#include <swarm/control/grid.hpp>
#include <swarm/control/kde.hpp>
#include <swarm/control/packing.hpp>
#include <swarm/control/pd_tracker.hpp>
#include <swarm/control/target.hpp>
#include <swarm/engine/world.hpp>
#include <swarm/scenario/config.hpp>

#include <cstdint>
#include <functional>
#include <stdexcept>
#include <memory>
#include <string>
#include <vector>

namespace swarm::scenario {

struct SimulationModel {
  ScenarioConfig config;
  control::Grid grid;
  control::CellMask obstacle_mask;        // ny x nx, 1 inside an obstacle
  GridField p_star;                       // target density at t = 0, mass 1 (m^-2); SimulationState::p_star is
                                          // the current one (they differ in relay / moving-blob runs)
  GridField p_star_uncapped;              // the t = 0 target as specified (= p_star without --feasible-target)
  GridField p_star_capped;                // the t = 0 target capped at the packing limit (= p_star_uncapped if feasible)
  control::PackingCheck packing;          // of the t = 0 target, for the robots' total disc area
  std::vector<GridField> target_sequence;      // relay: every target, precomputed; empty = static or moving blob
  std::vector<double> target_switch_times_s;   // start time of each entry of target_sequence
  std::vector<int> failing_robots;        // indices that stop responding at fail_time (ascending)
  int robots_b = 0;                       // robots of the second type
  engine::WorldDescription world;         // arena, obstacles, bodies, noise, solver
  ScalarArray mass_kg;                    // per robot
  ScalarArray radius_m;                   // per robot
  ScalarArray max_force_N;                // per robot tracker force limit
  control::PdGains gains;
  control::FeedbackParams feedback;
  double speed_limit_m_per_s = 0.0;       // effective limit (config, capped by Box2D's translation limit)
};

// The stages of one control period, for the profile, numerical guards and test hooks.
enum class Stage { Kde, Field, Sampling, Tracker, Physics };
const char* stageName(Stage stage);

// Thrown when a NaN or inf appears: names the step, the stage and the robot (or grid cell).
class NumericalFault : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Seconds spent per stage, accumulated over the run (like Box2D's b2Profile).
struct StageProfile {
  double kde = 0, field = 0, sampling = 0, tracker = 0, physics = 0, total = 0;
};

struct SimulationState {
  double time_s = 0.0;
  std::int64_t steps = 0;                 // control periods done
  PointArray positions_m;
  PointArray velocities_m_per_s;
  PointArray velocity_targets_m_per_s;
  PointArray forces_N;
  GridField p_hat;                        // estimate of the current positions (m^-2)
  GridField vx_m_per_s, vy_m_per_s;       // field of the current p_hat
  control::FieldScratch field_scratch;
  control::PdTrackerState tracker;
  int limited_count = 0;                  // robots whose current target is speed-limited
  double l2_error = 0.0;                  // ||p_hat - p_star||_L2
  double mass = 0.0;                      // integral of p_hat over the arena
  engine::ContactStats contacts;

  GridField p_star;                       // the current target (m^-2), preallocated
  int target_index = 0;                   // relay: entry of target_sequence in force
  bool failed = false;                    // the failure has happened
  std::vector<unsigned char> responsive;  // per robot, 0 once failed (the KDE's active mask in vanish mode)
  int active_count = 0;                   // robots counted by the estimate

  // Stuck robots (only with obstacles): robot i is stuck when it touches an obstacle (gap between
  // disc and obstacle surface < 0.1 r_i) and has stayed within r_i of its anchor for >= 1 s. The
  // anchor is where the robot was when it last moved more than r_i away from the previous anchor.
  PointArray anchor_m;
  ScalarArray anchor_time_s;
  int stuck_count = 0;
};

// Time a robot must stay within one radius of its anchor to count as stuck.
inline constexpr double kStuckWindowSeconds = 1.0;
// Gap to an obstacle's surface, as a fraction of the radius, below which a robot touches it.
inline constexpr double kTouchingGapFraction = 0.1;

class Simulation {
 public:
  // Validates the configuration (throws InputError), builds the target, places the robots.
  explicit Simulation(const ScenarioConfig& config, std::vector<engine::Obstacle> obstacles = {});
  ~Simulation();

  void advance();  // one control period

  const SimulationModel& model() const { return model_; }
  const SimulationState& state() const { return state_; }
  const StageProfile& profile() const { return profile_; }
  // Seconds inside b2World::Step itself (Box2D's own timer), 0 in ideal mode: the baseline that
  // the loop's overhead is measured against.
  double box2dStepSeconds() const { return world_ ? world_->box2dStepSeconds() : 0.0; }
  const std::vector<std::string>& warnings() const { return warnings_; }

  // Test hook, called after every stage with the mutable state (fault injection). Empty in real runs.
  using StageHook = std::function<void(Stage, SimulationState&)>;
  void setStageHookForTesting(StageHook hook) { stage_hook_ = std::move(hook); }

 private:
  void updateControl();  // positions -> p_hat -> field -> velocity targets
  void stepPhysics();    // velocity targets -> trackers -> forces -> physics -> positions
  void guard(Stage stage);  // stops the run at the first non-finite value the stage produced
  void applyFailureIfDue();  // freezes the failing robots once time reaches fail_time
  void updateTarget();       // relay switch or moving blob at the current time
  void updateStuck();        // anchors and stuck count

  SimulationModel model_;
  SimulationState state_;
  StageProfile profile_;
  std::vector<std::string> warnings_;
  StageHook stage_hook_;
  std::unique_ptr<control::KernelDensityEstimator> kde_;
  std::unique_ptr<engine::World> world_;            // box2d mode
  std::unique_ptr<engine::PointWorld> point_world_; // ideal mode
};

// Samples n points from a grid density (cell by inverse CDF, then uniform inside the cell).
PointArray samplePointsFromGrid(const control::Grid& grid, const GridField& density, int n, Rng& rng);

}  // namespace swarm::scenario

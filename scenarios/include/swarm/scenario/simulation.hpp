// The closed loop. SimulationModel is the validated, immutable description of a run;
// SimulationState holds everything that changes, allocated once at construction.
// One control period (advance) reads as the data flow:
//   p_hat (of the current positions) -> feedback field -> velocity targets
//   -> per substep: PD trackers -> forces (+ engine-side actuator noise) -> Box2D step
//   -> positions -> p_hat, l2_error
#pragma once

#include <swarm/common/rng.hpp>
#include <swarm/control/feedback_field.hpp>
#include <swarm/control/grid.hpp>
#include <swarm/control/kde.hpp>
#include <swarm/control/pd_tracker.hpp>
#include <swarm/control/target.hpp>
#include <swarm/engine/world.hpp>
#include <swarm/scenario/config.hpp>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace swarm::scenario {

struct SimulationModel {
  ScenarioConfig config;
  control::Grid grid;
  control::CellMask obstacle_mask;        // ny x nx, 1 inside an obstacle
  GridField p_star;                       // target density, mass 1 (m^-2)
  engine::WorldDescription world;         // arena, obstacles, bodies, noise, solver
  ScalarArray mass_kg;                    // per robot
  ScalarArray radius_m;                   // per robot
  ScalarArray max_force_N;                // per robot tracker force limit
  control::PdGains gains;
  control::FeedbackParams feedback;
  double speed_limit_m_per_s = 0.0;       // effective limit (config, capped by Box2D's translation limit)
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
  GridField vx_m_per_s, vy_m_per_s;       // last field on the grid
  control::FieldScratch field_scratch;
  control::PdTrackerState tracker;
  int limited_count = 0;                  // robots whose target was speed-limited last period
  double l2_error = 0.0;                  // ||p_hat - p_star||_L2
  double mass = 0.0;                      // integral of p_hat over the arena
  engine::ContactStats contacts;
};

class Simulation {
 public:
  // Validates the configuration (throws InputError), builds the target, places the robots.
  explicit Simulation(const ScenarioConfig& config, std::vector<engine::Obstacle> obstacles = {});
  ~Simulation();

  void advance();  // one control period

  const SimulationModel& model() const { return model_; }
  const SimulationState& state() const { return state_; }
  const StageProfile& profile() const { return profile_; }
  const std::vector<std::string>& warnings() const { return warnings_; }

 private:
  void estimateDensity();
  void stepPhysics();

  SimulationModel model_;
  SimulationState state_;
  StageProfile profile_;
  std::vector<std::string> warnings_;
  std::unique_ptr<control::KernelDensityEstimator> kde_;
  std::unique_ptr<engine::World> world_;            // box2d mode
  std::unique_ptr<engine::PointWorld> point_world_; // ideal mode
};

// Samples n points from a grid density (cell by inverse CDF, then uniform inside the cell).
PointArray samplePointsFromGrid(const control::Grid& grid, const GridField& density, int n, Rng& rng);

}  // namespace swarm::scenario

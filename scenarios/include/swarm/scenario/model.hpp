// The closed model of a run (the mjModel half; the changing half is SimulationState in
// simulation.hpp): what the loop needs and nothing else, resolved from the configuration once by the
// factory and immutable afterwards. Its core sections (swarm, arena, time, parts and model, target)
// are declared here and registered like every part's section (model.cpp).
//
// A part's build sees the model and its own parameter section only (registry.hpp): a value two parts
// share is a model field here (sigma, the grid, the speed limit) or a shared section a part declares
// it reads (the density kernel, the paper's alpha, the Box2D solver).
#pragma once

#include <swarm/common/types.hpp>
#include <swarm/control/grid.hpp>
#include <swarm/control/packing.hpp>
#include <swarm/control/target.hpp>
#include <swarm/engine/world_description.hpp>
#include <swarm/scenario/config.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace swarm::scenario {

// --- core sections ---------------------------------------------------------------------------

// swarm: the robots' bodies and where they start.
struct SwarmParams {
  int robots = 1024;                // N
  double radius_m = 0.005;          // disc radius
  double mass_kg = 0.01;
  std::string initial = "uniform";  // initial distribution (target-spec grammar) or file:PATH
  // A second robot type (mixed swarms): a fraction_b of the robots has radius_b_m and mass_b_kg.
  double radius_b_m = 0.01;
  double mass_b_kg = 0.04;
  double fraction_b = 0.0;          // [0, 1]; 0 = one type
  double friction = 0.3;            // Coulomb coefficient of every contact (robot-robot, robot-wall)
  double restitution = 0.1;         // [0, 1]
};

// arena: the rectangle the robots live in (its obstacles: obstacles.hpp).
struct ArenaParams {
  double width_m = 1.0;
  double height_m = 1.0;
};

// time: the run's clock and seed.
struct TimeParams {
  double duration_s = 30.0;  // simulated time
  double dt_s = 0.02;        // control period
  int substeps = 4;          // plant substeps per control period (tracker rate)
  std::uint64_t seed = 1;
};

// parts and model: the parts of a control period by registered name, and what every part shares.
struct ModelParams {
  std::string plant = "box2d";               // robot dynamics (--physics is an alias)
  std::string estimator = "kde";             // positions -> p_hat
  std::string controller = "feedback";       // p_hat, p_star -> velocity targets
  std::string target_schedule = "static";    // p_star(t)
  double sigma_m2_per_s = 0.0005;            // robot diffusion (plant noise; the paper's law compensates it)
  int grid_nx = 64;                          // the grid of p_hat, p_star and the field
  int grid_ny = 64;
  double max_speed_m_per_s = 0.5;            // speed limit on every controller's targets (inf allowed)
};

// target: how every target is processed, whatever its schedule.
struct TargetParams {
  double smoothing_m = 0.02;     // Gaussian blur std applied to every target
  double floor_fraction = 0.01;  // floor, as a fraction of the uniform density
  bool feasible = false;         // cap p_star at the disc packing limit (control/packing.hpp)
};

// --- the model -------------------------------------------------------------------------------

// What --plant, --estimator, --controller and --target-schedule chose.
struct PartNames {
  std::string plant, estimator, controller, target_schedule;
};

struct PlantTraits {
  bool bodies = false;                   // robots have a size and collide (packing, contacts, placement)
  bool velocities_are_commands = false;  // velocities written are the held targets (guarded there already)
  bool headings = false;                 // the plant writes SwarmState::headings_rad
};

struct RobotType {
  double radius_m = 0.005;
  double mass_kg = 0.01;
};

// The scalars of the model: cheap, resolved and checked by validateConfig before anything is built
// (a part's validate hook sees these).
struct ModelSpec {
  std::string scenario;                // for titles
  int robots = 0;                      // N
  RobotType type_a, type_b;            // type b: robots_b robots spread evenly over the indices
  double fraction_b = 0.0;
  int robots_b = 0;
  double friction = 0.3, restitution = 0.1;
  engine::Arena arena;
  double duration_s = 0.0, dt_s = 0.0;
  int substeps = 1;
  std::uint64_t seed = 1;
  double sigma_m2_per_s = 0.0;
  control::Grid grid;
  double max_speed_m_per_s = 0.0;      // as configured (SimulationModel::speed_limit_m_per_s is the effective one)
  double target_smoothing_m = 0.0, target_floor_fraction = 0.0;
  bool feasible_target = false;
  PartNames parts;
  PlantTraits plant_traits;            // of the chosen plant, from its registration

  double substep_s() const { return dt_s / substeps; }
  // Whether robot `index` is of the second type.
  bool isTypeB(int index) const;
  // The processing every target gets (smoothing, floor); `warnings` null drops a font warning.
  control::TargetOptions targetOptions(std::vector<std::string>* warnings = nullptr) const;
  // The number of control periods of the run (duration / dt, rounded).
  std::int64_t controlPeriods() const;
};

struct SimulationModel : ModelSpec {
  engine::WorldDescription world;         // arena, obstacles, bodies (the Box2D plants add noise and solver)
  ScalarArray radius_m, mass_kg;          // per robot
  control::CellMask obstacle_mask;        // ny x nx, 1 inside an obstacle
  GridField p_star;                       // target density at t = 0, mass 1 (m^-2); SimulationState::p_star is
                                          // the current one (they differ in relay / moving-blob runs)
  GridField p_star_uncapped;              // the t = 0 target as specified (= p_star without --feasible-target)
  GridField p_star_capped;                // the t = 0 target capped at the packing limit (= p_star_uncapped if feasible)
  control::PackingCheck packing;          // of the t = 0 target, for the robots' total disc area
  double speed_limit_m_per_s = 0.0;       // effective limit (max-speed, capped by the plant's safe speed)
};

// Spreads round(fraction N) type-b robots evenly over the indices (the placement is random, so this
// mixes them in space too).
bool isRobotTypeB(int index, double fraction_b);
int robotsOfTypeB(int robots, double fraction_b);

// Throws InputError if `robots` robots of this plant would need more than 80% of physical memory
// (checked before anything is allocated): the loop's state holds ~25 doubles a robot, the plant its
// registration's bytes_per_robot (a Box2D body with its fixture, proxy and contacts: ~1 kB more).
void checkRobotMemory(const std::string& plant_name, int robots);
// The same check for any other size a run derives from its parameters (each robot's own estimate of
// a distributed estimator): InputError "<what> would need about X GiB, more than 80% of ...".
void checkMemory(const std::string& what, double needed_bytes);

// Times the loop acts on only at the end of a control period (samples, figures, switches, failures):
// "" when t is a whole number of periods of dt (to 1e-9 of a period), else the words of a warning,
// "NAME = T s is not a multiple of dt = DT s: it takes effect at the first period at or after it (t =
// T' s)", so that a request the loop rounds is never rounded silently.
std::string offControlPeriod(const std::string& name, double time_s, double dt_s);

// The most control periods a run may have: step counts and times stay exact in a double.
inline constexpr double kMaxControlPeriods = 9007199254740992.0;  // 2^53

// Resolves the core sections into the model's scalars and checks their relations (radius against
// arena, dt against duration, the memory N robots of the chosen plant need, the initial spec).
// Throws InputError.
ModelSpec resolveModelSpec(const ScenarioConfig& config);

// Checks a whole configuration: the core relations, then every section's and every chosen part's own
// validate hook (so --print-config and a sweep's pre-check refuse a bad combination before anything
// runs), and names the parameters set for parts the run does not use. Throws InputError. Returns
// warnings to print. Fast: builds nothing, decodes no image.
std::vector<std::string> validateConfig(const ScenarioConfig& config);

}  // namespace swarm::scenario

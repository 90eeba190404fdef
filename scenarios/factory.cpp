// The factory: validates a configuration, resolves it into the closed model (bodies, obstacles and
// their mask, the target and its packing check, the start positions) and builds every part by name
// from the registry, each reading the model and its own sections only.
#include "internal.hpp"

#include <swarm/common/array_file.hpp>
#include <swarm/common/format.hpp>
#include <swarm/common/stop.hpp>
#include <swarm/control/packing.hpp>
#include <swarm/control/target.hpp>
#include <swarm/engine/placement.hpp>
#include <swarm/engine/world_description.hpp>
#include <swarm/scenario/factory.hpp>
#include <swarm/scenario/obstacles.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

namespace swarm::scenario {
namespace {

// Seed of the placement stream, derived from the scenario seed (each part derives its own).
constexpr std::uint64_t kPlacementStream = 0x706c616365ull;

control::CellMask buildObstacleMask(const control::Grid& grid, const engine::WorldDescription& world) {
  control::CellMask mask = control::CellMask::Zero(grid.ny, grid.nx);
  if (world.obstacles.empty()) return mask;
  for (int iy = 0; iy < grid.ny; ++iy) {
    throwIfStopRequested("building the obstacle mask");
    for (int ix = 0; ix < grid.nx; ++ix)
      mask(iy, ix) = engine::isInsideAnyObstacle(world, Vec2(grid.cellCenterX(ix), grid.cellCenterY(iy))) ? 1 : 0;
  }
  return mask;
}

// --initial file:PATH (.npy or CSV, N x 2 in metres, row i = robot i): every row inside the arena
// and out of the obstacles; for plants with bodies, the engine's own placement check (whole discs
// inside, none overlapping another or an obstacle by more than 1e-9 r), named by the file.
PointArray readInitialPositions(const std::string& path, const SimulationModel& m) {
  const std::string what = "initial 'file:" + path + "'";
  const GridField raw = readArrayFile(path, what);
  if (raw.cols() != 2)
    throw InputError(what + ": " + std::to_string(raw.rows()) + " x " + std::to_string(raw.cols()) +
                     " array; positions are N x 2 (x, y in metres, one robot per row)");
  const int n = m.robots;
  if (raw.rows() != n)
    throw InputError(what + ": the file holds " + std::to_string(raw.rows()) + " robots, robots = " + std::to_string(n) +
                     "; set --robots " + std::to_string(raw.rows()));
  PointArray x(n, 2);
  x.col(0) = raw.col(0);
  x.col(1) = raw.col(1);
  if (m.plant_traits.bodies) {
    try {
      engine::checkRobotPositions(m.world, x);
    } catch (const InputError& e) {
      throw InputError(what + " (robot i = row i): " + e.what());
    }
    return x;
  }
  const engine::Arena& arena = m.world.arena;
  for (int i = 0; i < n; ++i) {
    const std::string row = what + ": row " + std::to_string(i) + " (" + formatNumber(x(i, 0)) + ", " +
                            formatNumber(x(i, 1)) + ") m";
    if (x(i, 0) < 0.0 || x(i, 0) > arena.width_m || x(i, 1) < 0.0 || x(i, 1) > arena.height_m)
      throw InputError(row + " is outside the arena [0, " + formatNumber(arena.width_m) + "] x [0, " +
                       formatNumber(arena.height_m) + "] m");
    if (engine::isInsideAnyObstacle(m.world, Vec2(x(i, 0), x(i, 1))))
      throw InputError(row + " is inside an obstacle");
  }
  return x;
}

// The bodies: one or two robot types, spread evenly over the indices.
void buildBodies(SimulationModel& m) {
  const int n = m.robots;
  m.world.robots.resize(static_cast<std::size_t>(n));
  m.mass_kg.resize(n);
  m.radius_m.resize(n);
  for (int i = 0; i < n; ++i) {
    const RobotType& type = m.isTypeB(i) ? m.type_b : m.type_a;
    m.radius_m(i) = type.radius_m;
    m.mass_kg(i) = type.mass_kg;
    m.world.robots[static_cast<std::size_t>(i)] = engine::RobotBody{type.radius_m, type.mass_kg, m.friction, m.restitution};
  }
}

double discArea_m2(const SimulationModel& m) {
  double area = 0.0;
  for (Eigen::Index i = 0; i < m.radius_m.size(); ++i) area += std::numbers::pi * m.radius_m(i) * m.radius_m(i);
  return area;
}

// The start: --initial file:PATH as given, else drawn once from the initial density (the target
// grammar without smoothing) by engine/placement, for bodies or points.
PointArray placeStart(const ScenarioConfig& config, const SimulationModel& m, std::vector<std::string>& warnings) {
  const std::string& initial = config.params<SwarmParams>().initial;
  if (initial.rfind("file:", 0) == 0) return readInitialPositions(initial.substr(5), m);
  control::TargetOptions options;
  options.smoothing_m = 0.0;
  options.floor_fraction = m.target_floor_fraction;
  options.parameter = "initial";
  options.warnings = &warnings;
  const GridField density = control::makeTargetDensity(initial, m.grid, m.obstacle_mask, options);
  Rng placement_rng(m.seed ^ kPlacementStream);
  return engine::placeRobots(m.world, density, m.plant_traits.bodies, placement_rng);
}

template <class Registration>
SectionReader readerFor(const ScenarioConfig& config, const Registration& registration, const char* kind) {
  return SectionReader(config.sections, registration.readable(), std::string(kind) + " '" + registration.name + "'");
}

// The model of a configuration and its target schedule (which gives p_star at t = 0).
std::unique_ptr<SimulationModel> buildModelWithTarget(const ScenarioConfig& config, std::vector<engine::Obstacle> extra_obstacles,
                                                      std::vector<std::string>& warnings,
                                                      std::unique_ptr<TargetSchedule>& target) {
  auto model = std::make_unique<SimulationModel>();
  SimulationModel& m = *model;
  static_cast<ModelSpec&>(m) = resolveModelSpec(config);
  control::validateGrid(m.grid);

  buildBodies(m);
  m.world.arena = m.arena;
  m.world.obstacles = makeObstacles(config.params<ObstacleParams>(), m.arena);
  m.world.obstacles.insert(m.world.obstacles.end(), extra_obstacles.begin(), extra_obstacles.end());
  m.obstacle_mask = buildObstacleMask(m.grid, m.world);

  // The target: the chosen schedule.
  const TargetScheduleRegistration& schedule = PartRegistry::instance().targetSchedule(m.parts.target_schedule);
  target = schedule.build(PartBuildContext(readerFor(config, schedule, "target schedule"), m, warnings));
  m.p_star_uncapped = target->initialTarget();
  // Packing: a peak denser than discs can pack is unreachable (control/packing.hpp).
  m.packing = control::checkPacking(m.p_star_uncapped, discArea_m2(m));
  m.p_star_capped = m.p_star_uncapped;
  if (!m.packing.feasible) {
    if (m.plant_traits.bodies) warnings.push_back(control::describeInfeasibility(m.packing));
    try {
      control::capDensityInPlace(m.grid, m.p_star_capped, m.packing.cap_density_per_m2, &m.obstacle_mask);
    } catch (const InputError&) {
      if (m.feasible_target) throw;  // only an error when the cap is asked for
      m.p_star_capped = m.p_star_uncapped;
    }
  }
  if (m.feasible_target) target->capAt(m.packing.cap_density_per_m2);
  m.p_star = m.feasible_target ? m.p_star_capped : m.p_star_uncapped;
  m.speed_limit_m_per_s = m.max_speed_m_per_s;
  return model;
}

}  // namespace

void checkControllerFits(const ControllerTraits& law, const std::string& law_name, const EstimatorTraits& estimator,
                         const std::string& estimator_name, const PlantTraits& plant, const std::string& plant_name) {
  const std::string controller = law_name.empty() ? std::string("this controller") : "controller '" + law_name + "'";
  if (law.knowledge == RobotKnowledge::OwnEstimate && !law.either_estimate && !estimator.local_estimates)
    throw InputError(controller + " uses each robot's own estimate, which estimator '" + estimator_name +
                     "' does not make: choose a distributed estimator (consensus or local-kde)");
  if (law.knowledge == RobotKnowledge::CentralEstimate && !law.either_estimate && estimator.central_for_evaluation_only)
    throw InputError(controller + " uses the central estimate p_hat, which estimator '" + estimator_name +
                     "' keeps for evaluation only (its robots know their own estimates): choose feedback-local");
  if (law.needs_headings && !plant.headings)
    throw InputError(controller + " steers by the robots' headings, which plant '" + plant_name +
                     "' does not have: choose a plant with headings (diff-drive)");
}

SimulationParts buildSimulationParts(const ScenarioConfig& config, std::vector<engine::Obstacle> extra_obstacles) {
  SimulationParts parts;
  parts.warnings = validateConfig(config);
  std::vector<std::string>& warnings = parts.warnings;
  parts.model = buildModelWithTarget(config, std::move(extra_obstacles), warnings, parts.target);
  SimulationModel& m = *parts.model;
  const PartRegistry& registry = PartRegistry::instance();

  // The robots start where placement put them; the plant writes the initial state.
  const PointArray start = placeStart(config, m, warnings);
  SwarmState& initial = parts.initial;
  parts.plant = buildPlant(config, m, start, initial, warnings);

  if (const double safe = parts.plant->maxCommandSpeed_m_per_s(); m.speed_limit_m_per_s > safe) {
    warnings.push_back("max-speed capped at " + formatNumber(safe) + " m/s: " +
                       parts.plant->maxCommandSpeedReason());
    m.speed_limit_m_per_s = safe;
  }

  const EstimatorRegistration& estimator = registry.estimator(m.parts.estimator);
  const ControllerRegistration& controller = registry.controller(m.parts.controller);
  checkControllerFits(controller.traits, controller.name, estimator.traits, estimator.name, m.plant_traits, m.parts.plant);
  parts.estimator_traits = estimator.traits;
  parts.controller_traits = controller.traits;
  parts.estimator = estimator.build(PartBuildContext(readerFor(config, estimator, "estimator"), m, warnings, &initial));
  parts.controller = buildController(config, controller.name, m, &initial, warnings).controller;
  for (const auto& behaviour : registry.behaviours()) {
    const PartBuildContext context(readerFor(config, behaviour, "behaviour"), m, warnings, &initial);
    if (behaviour.enabled(context)) parts.behaviours.push_back(behaviour.build(context));
  }
  return parts;
}

std::unique_ptr<SimulationModel> buildModel(const ScenarioConfig& config, std::vector<std::string>& warnings) {
  for (std::string& warning : validateConfig(config)) warnings.push_back(std::move(warning));
  std::unique_ptr<TargetSchedule> target;
  return buildModelWithTarget(config, {}, warnings, target);
}

std::unique_ptr<Plant> buildPlant(const ScenarioConfig& config, const SimulationModel& model, const PointArray& start,
                                  SwarmState& initial, std::vector<std::string>& warnings) {
  const int n = model.robots;
  if (start.rows() != n) throw ContractError("buildPlant: " + std::to_string(start.rows()) + " start positions for " +
                                             std::to_string(n) + " robots");
  initial.positions_m = PointArray::Zero(n, 2);
  initial.velocities_m_per_s = PointArray::Zero(n, 2);
  initial.forces_N = PointArray::Zero(n, 2);
  const PlantRegistration& plant = PartRegistry::instance().plant(model.parts.plant);
  std::unique_ptr<Plant> built = plant.build(
      PlantBuildContext(PartBuildContext(readerFor(config, plant, "plant"), model, warnings), start, initial));
  if (model.plant_traits.headings && initial.headings_rad.size() != n)
    throw ContractError("plant '" + plant.name + "' has headings but wrote " + std::to_string(initial.headings_rad.size()));
  return built;
}

BuiltController buildController(const ScenarioConfig& config, const std::string& name, const SimulationModel& model,
                                const SwarmState* state, std::vector<std::string>& warnings) {
  const ControllerRegistration& controller = PartRegistry::instance().controller(name);
  BuiltController built;
  built.name = controller.name;
  built.traits = controller.traits;
  built.controller = controller.build(PartBuildContext(readerFor(config, controller, "controller"), model, warnings, state));
  return built;
}

}  // namespace swarm::scenario

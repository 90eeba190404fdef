// The factory: the one reader of a ScenarioConfig. It validates it, derives the model (grid,
// bodies, obstacle mask, target and its packing check) and builds every part by name from the
// registry, each from its own parameter section.
#include "internal.hpp"

#include <swarm/common/array_file.hpp>
#include <swarm/common/format.hpp>
#include <swarm/common/stop.hpp>
#include <swarm/control/packing.hpp>
#include <swarm/control/target.hpp>
#include <swarm/engine/placement.hpp>
#include <swarm/engine/world_description.hpp>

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
PointArray readInitialPositions(const std::string& path, const SimulationModel& m, bool bodies) {
  const std::string what = "initial 'file:" + path + "'";
  const GridField raw = readArrayFile(path, what);
  if (raw.cols() != 2)
    throw InputError(what + ": " + std::to_string(raw.rows()) + " x " + std::to_string(raw.cols()) +
                     " array; positions are N x 2 (x, y in metres, one robot per row)");
  const int n = m.config.robots;
  if (raw.rows() != n)
    throw InputError(what + ": the file holds " + std::to_string(raw.rows()) + " robots, robots = " + std::to_string(n) +
                     "; set --robots " + std::to_string(raw.rows()));
  PointArray x(n, 2);
  x.col(0) = raw.col(0);
  x.col(1) = raw.col(1);
  if (bodies) {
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

}  // namespace

SimulationParts buildSimulationParts(const ScenarioConfig& config, std::vector<engine::Obstacle> obstacles) {
  SimulationParts parts;
  parts.warnings = validateConfig(config);
  std::vector<std::string>& warnings = parts.warnings;
  parts.model = std::make_unique<SimulationModel>();
  SimulationModel& m = *parts.model;
  const ScenarioConfig& c = m.config = config;
  const int n = c.robots;
  const PartRegistry& registry = PartRegistry::instance();
  const PlantRegistration& plant = registry.plant(c.plant);

  m.grid = control::Grid{c.grid_nx, c.grid_ny, c.arena_width_m, c.arena_height_m};
  control::validateGrid(m.grid);

  // The bodies: one or two robot types, spread evenly over the indices.
  m.world.arena = engine::Arena{c.arena_width_m, c.arena_height_m};
  m.world.obstacles = std::move(obstacles);
  m.world.robots.resize(static_cast<std::size_t>(n));
  m.mass_kg.resize(n);
  m.radius_m.resize(n);
  double disc_area_m2 = 0.0;
  for (int i = 0; i < n; ++i) {
    const bool b = isRobotTypeB(i, c.fraction_b);
    m.radius_m(i) = b ? c.radius_b_m : c.radius_m;
    m.mass_kg(i) = b ? c.mass_b_kg : c.mass_kg;
    m.robots_b += b ? 1 : 0;
    m.world.robots[static_cast<std::size_t>(i)] = engine::RobotBody{m.radius_m(i), m.mass_kg(i), c.friction, c.restitution};
    disc_area_m2 += std::numbers::pi * m.radius_m(i) * m.radius_m(i);
  }
  m.obstacle_mask = buildObstacleMask(m.grid, m.world);

  // The target: the first schedule that applies (relay, moving blob, else the fixed target).
  const PartBuildContext context{c, m, warnings, nullptr};
  for (const auto& schedule : registry.targetSchedules())
    if (schedule.applies(c)) {
      parts.target = schedule.build(context);
      break;
    }
  if (!parts.target) throw ContractError("no target schedule applies (the static one is registered last)");
  m.p_star_uncapped = parts.target->initialTarget();
  // Packing: a peak denser than discs can pack is unreachable (control/packing.hpp).
  m.packing = control::checkPacking(m.p_star_uncapped, disc_area_m2);
  m.p_star_capped = m.p_star_uncapped;
  if (!m.packing.feasible) {
    if (plant.bodies) warnings.push_back(control::describeInfeasibility(m.packing));
    try {
      control::capDensityInPlace(m.grid, m.p_star_capped, m.packing.cap_density_per_m2, &m.obstacle_mask);
    } catch (const InputError&) {
      if (c.feasible_target) throw;  // only an error when the cap is asked for
      m.p_star_capped = m.p_star_uncapped;
    }
  }
  if (c.feasible_target) parts.target->capAt(m.packing.cap_density_per_m2);
  m.p_star = c.feasible_target ? m.p_star_capped : m.p_star_uncapped;

  // The plant places the robots (initial spec: the target grammar without smoothing).
  Rng placement_rng(c.seed ^ kPlacementStream);
  control::TargetOptions initial_options;
  initial_options.smoothing_m = 0.0;
  initial_options.floor_fraction = c.target_floor;
  initial_options.parameter = "initial";
  initial_options.warnings = &warnings;
  const bool from_file = c.initial.rfind("file:", 0) == 0;
  const GridField initial_density =
      control::makeTargetDensity(from_file ? std::string("uniform") : c.initial, m.grid, m.obstacle_mask, initial_options);
  PointArray file_positions;
  if (from_file) file_positions = readInitialPositions(c.initial.substr(5), m, plant.bodies);
  SwarmState& initial = parts.initial;
  initial.positions_m = PointArray::Zero(n, 2);
  initial.velocities_m_per_s = PointArray::Zero(n, 2);
  initial.forces_N = PointArray::Zero(n, 2);
  const PlantBuildContext plant_context{
      {c, m, warnings, nullptr}, initial_density, placement_rng, initial, from_file ? &file_positions : nullptr};
  parts.plant = plant.build(plant_context);
  const PlantTraits traits = parts.plant->traits();
  if (traits.headings && initial.headings_rad.size() != n)
    throw ContractError("plant '" + c.plant + "' has headings but wrote " + std::to_string(initial.headings_rad.size()));

  m.speed_limit_m_per_s = c.max_speed_m_per_s;
  if (const double safe = parts.plant->maxCommandSpeed_m_per_s(); m.speed_limit_m_per_s > safe) {
    warnings.push_back("max-speed capped at " + std::to_string(safe) + " m/s: " +
                       parts.plant->maxCommandSpeedReason());
    m.speed_limit_m_per_s = safe;
  }

  const PartBuildContext placed{c, m, warnings, &parts.initial};
  parts.estimator = registry.estimator(c.estimator).build(placed);
  parts.controller = registry.controller(c.controller).build(placed);
  // A law must get what it reads: robots of a distributed estimator do not know the central p_hat.
  const EstimatorTraits estimates = parts.estimator->traits();
  const ControllerTraits reads = parts.controller->traits();
  if (reads.reads_local_estimates && !estimates.local_estimates)
    throw InputError("controller '" + c.controller + "' uses each robot's own estimate, which estimator '" + c.estimator +
                     "' does not make: choose a distributed estimator (consensus or local-kde)");
  if (reads.reads_central_estimate && estimates.central_for_evaluation_only)
    throw InputError("controller '" + c.controller + "' uses the central estimate p_hat, which estimator '" + c.estimator +
                     "' keeps for evaluation only (its robots know their own estimates): choose feedback-local");
  for (const auto& behaviour : registry.behaviours())
    if (behaviour.enabled(c, m)) parts.behaviours.push_back(behaviour.build(placed));
  return parts;
}

}  // namespace swarm::scenario

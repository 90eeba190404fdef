#include <swarm/scenario/simulation.hpp>

#include <swarm/engine/placement.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>

namespace swarm::scenario {
namespace {

using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Seeds of independent streams, derived from the one scenario seed.
constexpr std::uint64_t kPlacementStream = 0x706c616365ull;
constexpr std::uint64_t kNoiseStream = 0x6e6f697365ull;

control::CellMask buildObstacleMask(const control::Grid& grid, const engine::WorldDescription& world) {
  control::CellMask mask = control::CellMask::Zero(grid.ny, grid.nx);
  if (world.obstacles.empty()) return mask;
  for (int iy = 0; iy < grid.ny; ++iy)
    for (int ix = 0; ix < grid.nx; ++ix)
      mask(iy, ix) = engine::isInsideAnyObstacle(world, Vec2(grid.cellCenterX(ix), grid.cellCenterY(iy))) ? 1 : 0;
  return mask;
}

control::TargetOptions targetOptions(const ScenarioConfig& c) {
  control::TargetOptions options;
  options.smoothing_m = c.target_smoothing_m;
  options.floor_fraction = c.target_floor;
  return options;
}

// First row of a matrix holding a non-finite value, or -1.
template <class Matrix>
Eigen::Index firstNonFiniteRow(const Matrix& m) {
  if (m.allFinite()) return -1;
  for (Eigen::Index r = 0; r < m.rows(); ++r)
    if (!m.row(r).allFinite()) return r;
  return -1;
}

}  // namespace

const char* stageName(Stage stage) {
  switch (stage) {
    case Stage::Kde: return "density estimate";
    case Stage::Field: return "feedback field";
    case Stage::Sampling: return "velocity targets";
    case Stage::Tracker: return "PD tracker forces";
    case Stage::Physics: return "physics";
  }
  return "?";
}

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
      if (auto r = firstNonFiniteRow(s.velocities_m_per_s); r >= 0) fail("velocity", r, "robot");
      break;
  }
}

PointArray samplePointsFromGrid(const control::Grid& grid, const GridField& density, int n, Rng& rng) {
  std::vector<double> cdf(static_cast<std::size_t>(density.size()));
  std::partial_sum(density.data(), density.data() + density.size(), cdf.begin());
  PointArray points(n, 2);
  for (int i = 0; i < n; ++i) {
    const double u = rng.uniform() * cdf.back();
    const auto cell = static_cast<int>(std::upper_bound(cdf.begin(), cdf.end(), u) - cdf.begin());
    const int index = std::min(cell, static_cast<int>(cdf.size()) - 1);
    const int iy = index / grid.nx;
    const int ix = index % grid.nx;
    points(i, 0) = (ix + rng.uniform()) * grid.dx();
    points(i, 1) = (iy + rng.uniform()) * grid.dy();
  }
  return points;
}

Simulation::Simulation(const ScenarioConfig& config, std::vector<engine::Obstacle> obstacles) {
  warnings_ = validateConfig(config);
  SimulationModel& m = model_;
  const ScenarioConfig& c = m.config = config;
  const int n = c.robots;

  m.grid = control::Grid{c.grid_nx, c.grid_ny, c.arena_width_m, c.arena_height_m};
  control::validateGrid(m.grid);

  m.world.arena = engine::Arena{c.arena_width_m, c.arena_height_m};
  m.world.obstacles = std::move(obstacles);
  m.world.robots.assign(static_cast<std::size_t>(n),
                        engine::RobotBody{c.radius_m, c.mass_kg, c.friction, c.restitution});
  m.world.noise = engine::ActuatorNoise{c.sigma_m2_per_s, c.kp_per_s};
  m.world.solver = engine::SolverSettings{c.velocity_iterations, c.position_iterations};
  if (c.physics == PhysicsMode::Box2d) engine::validateDescription(m.world);

  m.obstacle_mask = buildObstacleMask(m.grid, m.world);
  m.p_star = control::makeTargetDensity(c.target, m.grid, m.obstacle_mask, targetOptions(c));

  m.gains = control::PdGains{c.kp_per_s, c.kd};
  m.feedback = control::FeedbackParams{c.alpha_m2_per_s, c.sigma_m2_per_s};
  m.mass_kg = ScalarArray::Constant(n, c.mass_kg);
  m.radius_m = ScalarArray::Constant(n, c.radius_m);
  m.max_force_N = ScalarArray::Constant(n, c.mass_kg * c.max_accel_m_per_s2);

  // Initial positions from the initial spec (same grammar as targets, no smoothing).
  Rng placement_rng(c.seed ^ kPlacementStream);
  control::TargetOptions initial_options = targetOptions(c);
  initial_options.smoothing_m = 0.0;
  const GridField initial_density =
      control::makeTargetDensity(c.initial, m.grid, m.obstacle_mask, initial_options);
  const std::uint64_t noise_seed = c.seed ^ kNoiseStream;

  m.speed_limit_m_per_s = c.max_speed_m_per_s;
  if (c.physics == PhysicsMode::Box2d) {
    control::validateGains(m.gains, c.substepSeconds());
    const control::Grid& grid = m.grid;
    const engine::PlacementDensity density = [&grid, &initial_density](const Vec2& p) {
      const int ix = std::clamp(static_cast<int>(p.x() / grid.dx()), 0, grid.nx - 1);
      const int iy = std::clamp(static_cast<int>(p.y() / grid.dy()), 0, grid.ny - 1);
      return initial_density(iy, ix);
    };
    const PointArray start = engine::sampleRobotPositions(m.world, density, placement_rng);
    world_ = std::make_unique<engine::World>(m.world, start, noise_seed);
    // Keep a substep's travel inside Box2D's translation limit, with room for noise.
    const double safe = 0.5 * world_->maxSafeSpeed(c.substepSeconds());
    if (m.speed_limit_m_per_s > safe) {
      warnings_.push_back("max-speed capped at " + std::to_string(safe) +
                          " m/s: faster robots would exceed Box2D's per-substep translation limit "
                          "(raise substeps to allow more)");
      m.speed_limit_m_per_s = safe;
    }
  } else {
    const PointArray start = samplePointsFromGrid(m.grid, initial_density, n, placement_rng);
    point_world_ = std::make_unique<engine::PointWorld>(m.world.arena, start, c.sigma_m2_per_s, noise_seed);
  }

  SimulationState& s = state_;
  s.positions_m = world_ ? world_->positions() : point_world_->positions();
  s.velocities_m_per_s = PointArray::Zero(n, 2);
  s.velocity_targets_m_per_s = PointArray::Zero(n, 2);
  s.forces_N = PointArray::Zero(n, 2);
  s.p_hat = m.grid.zeros();
  s.vx_m_per_s = m.grid.zeros();
  s.vy_m_per_s = m.grid.zeros();
  s.field_scratch.grad_x = m.grid.zeros();
  s.field_scratch.grad_y = m.grid.zeros();
  s.tracker.reset(n);

  kde_ = std::make_unique<control::KernelDensityEstimator>(m.grid, c.bandwidth_m, n);
  updateControl();
  profile_ = StageProfile{};  // the profile covers control periods only
}

Simulation::~Simulation() = default;

void Simulation::updateControl() {
  const SimulationModel& m = model_;
  SimulationState& s = state_;
  auto start = Clock::now();
  kde_->estimate(s.positions_m, s.p_hat);
  s.l2_error = control::l2Distance(m.grid, s.p_hat, m.p_star);
  s.mass = control::integrate(m.grid, s.p_hat);
  profile_.kde += secondsSince(start);
  guard(Stage::Kde);

  if (m.config.controller == ControllerMode::None) {
    s.velocity_targets_m_per_s.setZero();
    s.limited_count = 0;
    return;
  }
  start = Clock::now();
  control::computeFeedbackField(m.grid, s.p_hat, m.p_star, m.feedback, s.vx_m_per_s, s.vy_m_per_s,
                                s.field_scratch);
  profile_.field += secondsSince(start);
  guard(Stage::Field);
  start = Clock::now();
  s.limited_count = control::sampleVelocityTargets(m.grid, s.vx_m_per_s, s.vy_m_per_s, s.positions_m,
                                                   m.speed_limit_m_per_s, s.velocity_targets_m_per_s);
  profile_.sampling += secondsSince(start);
  guard(Stage::Sampling);
}

void Simulation::advance() {
  const auto period_start = Clock::now();
  stepPhysics();
  state_.time_s = static_cast<double>(++state_.steps) * model_.config.dt_s;
  updateControl();
  profile_.total += secondsSince(period_start);
}

void Simulation::stepPhysics() {
  const SimulationModel& m = model_;
  SimulationState& s = state_;
  if (point_world_) {
    const auto start = Clock::now();
    point_world_->step(s.velocity_targets_m_per_s, m.config.dt_s);
    s.positions_m = point_world_->positions();
    s.velocities_m_per_s = point_world_->velocities();
    profile_.physics += secondsSince(start);
    guard(Stage::Physics);
    return;
  }
  const double h = m.config.substepSeconds();
  for (int sub = 0; sub < m.config.substeps; ++sub) {
    auto start = Clock::now();
    control::computeTrackerForces(m.gains, m.mass_kg, m.max_force_N, s.velocity_targets_m_per_s,
                                  world_->velocities(), h, s.tracker, s.forces_N);
    profile_.tracker += secondsSince(start);
    guard(Stage::Tracker);
    start = Clock::now();
    world_->step(s.forces_N, h, 1);
    profile_.physics += secondsSince(start);
  }
  s.positions_m = world_->positions();
  s.velocities_m_per_s = world_->velocities();
  s.contacts = world_->contacts();
  guard(Stage::Physics);
}

}  // namespace swarm::scenario

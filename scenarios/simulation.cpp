#include <swarm/scenario/simulation.hpp>

#include <swarm/common/parallel.hpp>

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
constexpr std::uint64_t kFailureStream = 0x6661696cull;

// The moving blob at time t: a Gaussian circling the arena centre once per period, floored,
// masked and normalised like every target, capped at cap_per_m2 if > 0. Writes into `out`
// (ny x nx) without allocating.
void fillMovingBlob(const control::Grid& grid, const control::CellMask& mask, const ScenarioConfig& c,
                    double cap_per_m2, double t_s, GridField& out) {
  const double turn = 2.0 * 3.14159265358979323846 * t_s / c.moving_blob_period_s;
  const double orbit = 0.3 * std::min(c.arena_width_m, c.arena_height_m);
  const double cx = 0.5 * c.arena_width_m + orbit * std::cos(turn);
  const double cy = 0.5 * c.arena_height_m + orbit * std::sin(turn);
  // Smoothing a Gaussian by a Gaussian adds the variances.
  const double var = c.moving_blob_std_m * c.moving_blob_std_m + c.target_smoothing_m * c.target_smoothing_m;
  const double floor = c.target_floor / (c.arena_width_m * c.arena_height_m);
  const bool masked = mask.size() == out.size();
  for (int iy = 0; iy < grid.ny; ++iy)
    for (int ix = 0; ix < grid.nx; ++ix) {
      const double dx = grid.cellCenterX(ix) - cx, dy = grid.cellCenterY(iy) - cy;
      const bool blocked = masked && mask(iy, ix) != 0;
      out(iy, ix) = (blocked ? 0.0 : std::exp(-0.5 * (dx * dx + dy * dy) / var)) + floor;
    }
  out /= control::integrate(grid, out);
  if (cap_per_m2 > 0.0) control::capDensityInPlace(grid, out, cap_per_m2, &mask);
}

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
      // Point robots move with their velocity targets, which the sampling guard has checked.
      if (world_)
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
    disc_area_m2 += 3.14159265358979323846 * m.radius_m(i) * m.radius_m(i);
  }
  m.world.noise = engine::ActuatorNoise{c.sigma_m2_per_s, c.kp_per_s};
  m.world.solver = engine::SolverSettings{c.velocity_iterations, c.position_iterations};
  if (c.physics == PhysicsMode::Box2d) engine::validateDescription(m.world);

  m.obstacle_mask = buildObstacleMask(m.grid, m.world);
  // Targets: the fixed one, a relay sequence (precomputed) or a moving blob (rebuilt per period).
  if (!c.targets.empty()) {
    for (const auto& entry : parseTargetSequence(c.targets)) {
      m.target_sequence.push_back(control::makeTargetDensity(entry.spec, m.grid, m.obstacle_mask, targetOptions(c)));
      m.target_switch_times_s.push_back(entry.time_s);
    }
    m.p_star_uncapped = m.target_sequence.front();
  } else if (c.moving_blob_period_s > 0.0) {
    m.p_star_uncapped = m.grid.zeros();
    fillMovingBlob(m.grid, m.obstacle_mask, c, 0.0, 0.0, m.p_star_uncapped);
  } else {
    m.p_star_uncapped = control::makeTargetDensity(c.target, m.grid, m.obstacle_mask, targetOptions(c));
  }
  // Packing: a peak denser than discs can pack is unreachable (control/packing.hpp).
  m.packing = control::checkPacking(m.p_star_uncapped, disc_area_m2);
  m.p_star_capped = m.p_star_uncapped;
  if (!m.packing.feasible) {
    if (c.physics == PhysicsMode::Box2d) warnings_.push_back(control::describeInfeasibility(m.packing));
    try {
      control::capDensityInPlace(m.grid, m.p_star_capped, m.packing.cap_density_per_m2, &m.obstacle_mask);
    } catch (const InputError&) {
      if (c.feasible_target) throw;  // only an error when the cap is asked for
      m.p_star_capped = m.p_star_uncapped;
    }
  }
  if (c.feasible_target)
    for (auto& target : m.target_sequence)
      control::capDensityInPlace(m.grid, target, m.packing.cap_density_per_m2, &m.obstacle_mask);
  m.p_star = c.feasible_target ? m.p_star_capped : m.p_star_uncapped;

  m.gains = control::PdGains{c.kp_per_s, c.kd};
  m.feedback = control::FeedbackParams{c.alpha_m2_per_s, c.sigma_m2_per_s};
  m.max_force_N = m.mass_kg * c.max_accel_m_per_s2;

  // The failing robots: a seeded random subset, independent of the placement and noise streams.
  if (c.fail_fraction > 0.0) {
    const int count = static_cast<int>(std::floor(c.fail_fraction * n + 0.5));
    std::vector<int> order(static_cast<std::size_t>(n));
    std::iota(order.begin(), order.end(), 0);
    Rng failure_rng(c.seed ^ kFailureStream);
    for (int i = 0; i < count; ++i) {  // partial Fisher-Yates
      const int j = i + std::min(n - i - 1, static_cast<int>(failure_rng.uniform() * (n - i)));
      std::swap(order[static_cast<std::size_t>(i)], order[static_cast<std::size_t>(j)]);
    }
    m.failing_robots.assign(order.begin(), order.begin() + count);
    std::sort(m.failing_robots.begin(), m.failing_robots.end());
  }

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
  s.p_star = m.p_star;
  s.responsive.assign(static_cast<std::size_t>(n), 1);
  s.active_count = n;
  if (!m.world.obstacles.empty()) {
    s.anchor_m = s.positions_m;
    s.anchor_time_s = ScalarArray::Zero(n);
  }

  kde_ = std::make_unique<control::KernelDensityEstimator>(m.grid, c.bandwidth_m, n);
  applyFailureIfDue();
  updateControl();
  profile_ = StageProfile{};  // the profile covers control periods only
}

Simulation::~Simulation() = default;

void Simulation::updateControl() {
  const SimulationModel& m = model_;
  SimulationState& s = state_;
  auto start = Clock::now();
  const bool vanished = s.failed && m.config.fail_mode == FailMode::Vanish;
  kde_->estimate(s.positions_m, s.p_hat, vanished ? &s.responsive : nullptr);
  s.l2_error = control::l2Distance(m.grid, s.p_hat, s.p_star);
  s.mass = control::integrate(m.grid, s.p_hat);
  profile_.kde += secondsSince(start);
  guard(Stage::Kde);

  if (m.config.controller == ControllerMode::None) {
    s.velocity_targets_m_per_s.setZero();
    s.limited_count = 0;
    return;
  }
  start = Clock::now();
  control::computeFeedbackField(m.grid, s.p_hat, s.p_star, m.feedback, s.vx_m_per_s, s.vy_m_per_s,
                                s.field_scratch);
  profile_.field += secondsSince(start);
  guard(Stage::Field);
  start = Clock::now();
  s.limited_count = control::sampleVelocityTargets(m.grid, s.vx_m_per_s, s.vy_m_per_s, s.positions_m,
                                                   m.speed_limit_m_per_s, s.velocity_targets_m_per_s);
  if (s.failed)  // failed robots do not respond
    for (const int i : m.failing_robots) s.velocity_targets_m_per_s.row(i).setZero();
  profile_.sampling += secondsSince(start);
  guard(Stage::Sampling);
}

void Simulation::advance() {
  const auto period_start = Clock::now();
  stepPhysics();
  state_.time_s = static_cast<double>(++state_.steps) * model_.config.dt_s;
  applyFailureIfDue();
  updateTarget();
  updateStuck();
  updateControl();
  profile_.total += secondsSince(period_start);
}

void Simulation::applyFailureIfDue() {
  const SimulationModel& m = model_;
  SimulationState& s = state_;
  if (s.failed || m.failing_robots.empty() || s.time_s + 1e-9 * m.config.dt_s < m.config.fail_time_s) return;
  for (const int i : m.failing_robots) {
    if (world_) world_->freezeRobot(i);
    else point_world_->freezeRobot(i);
    s.responsive[static_cast<std::size_t>(i)] = 0;
    s.velocities_m_per_s.row(i).setZero();
  }
  s.failed = true;
  if (m.config.fail_mode == FailMode::Vanish) s.active_count -= static_cast<int>(m.failing_robots.size());
}

void Simulation::updateTarget() {
  const SimulationModel& m = model_;
  SimulationState& s = state_;
  if (m.config.moving_blob_period_s > 0.0) {
    fillMovingBlob(m.grid, m.obstacle_mask, m.config, m.config.feasible_target ? m.packing.cap_density_per_m2 : 0.0,
                   s.time_s, s.p_star);
    return;
  }
  const double eps = 1e-9 * m.config.dt_s;
  bool switched = false;
  while (s.target_index + 1 < static_cast<int>(m.target_sequence.size()) &&
         s.time_s + eps >= m.target_switch_times_s[static_cast<std::size_t>(s.target_index) + 1]) {
    ++s.target_index;
    switched = true;
  }
  if (switched) s.p_star = m.target_sequence[static_cast<std::size_t>(s.target_index)];  // same size: no allocation
}

void Simulation::updateStuck() {
  const SimulationModel& m = model_;
  SimulationState& s = state_;
  if (m.world.obstacles.empty()) return;
  const double window = kStuckWindowSeconds - 1e-9 * m.config.dt_s;
  int stuck = 0;
  for (Eigen::Index i = 0; i < s.positions_m.rows(); ++i) {
    const double r = m.radius_m(i);
    if ((s.positions_m.row(i) - s.anchor_m.row(i)).squaredNorm() > r * r) {
      s.anchor_m.row(i) = s.positions_m.row(i);
      s.anchor_time_s(i) = s.time_s;
      continue;
    }
    if (s.responsive[static_cast<std::size_t>(i)] == 0 || s.time_s - s.anchor_time_s(i) < window) continue;
    const Vec2 p(s.positions_m(i, 0), s.positions_m(i, 1));
    if (engine::isInsideAnyObstacle(m.world, p, (1.0 + kTouchingGapFraction) * r)) ++stuck;
  }
  s.stuck_count = stuck;
}

void Simulation::stepPhysics() {
  const SimulationModel& m = model_;
  SimulationState& s = state_;
  if (point_world_) {
    const auto start = Clock::now();
    point_world_->step(s.velocity_targets_m_per_s, m.config.dt_s, s.positions_m);
    // Point robots moved with their targets (failed robots' targets are zero), so the targets
    // become this period's velocities by a swap, not a 16 MB copy at 1M robots; updateControl
    // rewrites every target before anything reads them.
    s.velocities_m_per_s.swap(s.velocity_targets_m_per_s);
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

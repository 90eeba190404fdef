// Engine demo: disc robots driven toward the arena centre by the PD tracker, so they crowd.
// Prints, every simulated second: time, mean distance to the centre, touching contacts,
// max penetration / radius, and the mean wall time per Box2D step.
//
//   engine_demo [--robots N] [--seconds S] [--radius-m R] [--arena-m L] [--sigma S] [--seed K] [--version]
//
// The arena defaults to 1 m for N <= 1000 and grows as sqrt(N / 1000) beyond, so the disc area
// fraction stays at the N = 1000 value (0.079 for 5 mm robots) and N = 10000 can be placed.
#include <swarm/control/pd_tracker.hpp>
#include <swarm/engine/placement.hpp>
#include <swarm/engine/world.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "swarm_version_info.hpp"  // generated at build time (cmake/version.cmake)

namespace {

struct Options {
  int robots = 1000;
  double seconds = 10.0;
  double radius_m = 0.005;
  double arena_m = 0.0;  // 0: derived from robots
  double sigma_m2_per_s = 1e-5;
  unsigned long seed = 1;
};

Options parseOptions(int argc, char** argv) {
  Options options;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (i + 1 >= argc) throw swarm::InputError("option " + flag + " needs a value");
    const char* value = argv[++i];
    if (flag == "--robots") options.robots = std::atoi(value);
    else if (flag == "--seconds") options.seconds = std::atof(value);
    else if (flag == "--radius-m") options.radius_m = std::atof(value);
    else if (flag == "--arena-m") options.arena_m = std::atof(value);
    else if (flag == "--sigma") options.sigma_m2_per_s = std::atof(value);
    else if (flag == "--seed") options.seed = std::strtoul(value, nullptr, 10);
    else throw swarm::InputError("unknown option " + flag);
  }
  if (options.robots < 1) throw swarm::InputError("--robots must be >= 1");
  if (options.arena_m <= 0.0) options.arena_m = std::max(1.0, std::sqrt(options.robots / 1000.0));
  return options;
}

int run(const Options& options) {
  using namespace swarm;
  using Clock = std::chrono::steady_clock;

  engine::WorldDescription description;
  description.arena = {options.arena_m, options.arena_m};
  engine::RobotBody body;
  body.radius_m = options.radius_m;
  body.mass_kg = 0.01;
  description.robots.assign(options.robots, body);
  const control::PdGains gains{20.0, 0.0};
  description.noise = {options.sigma_m2_per_s, gains.kp_per_s};

  Rng placement_rng(options.seed);
  const PointArray start = engine::sampleRobotPositions(description, {}, placement_rng);
  engine::World world(description, start, options.seed + 1);

  const int n = options.robots;
  const double substep_s = 0.002;
  const int substeps_per_period = 10;  // control period 0.02 s, as in the paper
  const double max_speed_m_per_s = std::min(0.1, 0.2 * world.maxSafeSpeed(substep_s));
  const double slow_radius_m = 0.05 * options.arena_m;
  const Vec2 centre(0.5 * options.arena_m, 0.5 * options.arena_m);

  const ScalarArray mass_kg = ScalarArray::Constant(n, body.mass_kg);
  const ScalarArray max_force_N = mass_kg * 2.0;  // 2 m/s^2
  control::PdTrackerState tracker;
  tracker.reset(n);
  PointArray v_ref(n, 2), forces(n, 2);

  std::printf("engine_demo: %d robots, radius %.4g m, arena %.4g m, sigma %.3g m^2/s, "
              "substep %.4g s\n",
              n, options.radius_m, options.arena_m, options.sigma_m2_per_s, substep_s);
  std::printf("%6s %14s %9s %14s %12s\n", "t_s", "mean_dist_m", "contacts", "max_pen/r",
              "step_ms");
  const int substeps_per_second = static_cast<int>(std::lround(1.0 / substep_s));
  const int total = static_cast<int>(std::lround(options.seconds / substep_s));
  double step_seconds = 0.0, all_step_seconds = 0.0;
  for (int k = 1; k <= total; ++k) {
    if ((k - 1) % substeps_per_period == 0) {
      for (int i = 0; i < n; ++i) {
        const Vec2 offset = centre - world.positions().row(i).transpose();
        const double distance = offset.norm();
        const double speed = max_speed_m_per_s * std::min(1.0, distance / slow_radius_m);
        const Vec2 v = distance > 0.0 ? Vec2(offset * (speed / distance)) : Vec2::Zero();
        v_ref.row(i) = v.transpose();
      }
    }
    control::computeTrackerForces(gains, mass_kg, max_force_N, v_ref, world.velocities(),
                                  substep_s, tracker, forces);
    const auto before = Clock::now();
    world.step(forces, substep_s, 1);
    step_seconds += std::chrono::duration<double>(Clock::now() - before).count();
    if (k % substeps_per_second == 0) {
      const double mean_distance =
          (world.positions().rowwise() - centre.transpose()).rowwise().norm().mean();
      std::printf("%6.1f %14.5f %9d %14.4f %12.4f\n", k * substep_s, mean_distance,
                  world.contacts().touching_pairs,
                  world.contacts().max_penetration_m / options.radius_m,
                  1e3 * step_seconds / substeps_per_second);
      std::fflush(stdout);
      all_step_seconds += step_seconds;
      step_seconds = 0.0;
    }
  }
  const int timed = total - total % substeps_per_second;
  std::printf("mean Box2D step: %.4f ms over %d steps\n", 1e3 * all_step_seconds / std::max(1, timed),
              timed);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i)
    if (std::string(argv[i]) == "--version") {
      std::printf("engine_demo (swarmfield %s, git %s)\n", SWARM_VERSION, SWARM_GIT_COMMIT);
      return 0;
    }
  try {
    return run(parseOptions(argc, argv));
  } catch (const swarm::InputError& e) {
    std::fprintf(stderr, "engine_demo: %s\n", e.what());
    return 2;
  }
}

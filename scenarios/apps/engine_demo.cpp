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
#include <swarm/scenario/config.hpp>
#include <swarm/scenario/outputs.hpp>
#include <swarm/scenario/run.hpp>
#include <swarm/scenario/version.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <stdexcept>
#include <limits>
#include <string>
#include <vector>

namespace {

namespace sc = swarm::scenario;

struct Options {
  int robots = 1000;
  double seconds = 10.0;
  double radius_m = 0.005;
  double arena_m = 0.0;  // 0: derived from robots
  double sigma_m2_per_s = 1e-5;
  unsigned long long seed = 1;
};

// One option: its flag, help and how its value is read (the scenarios' own readers and messages).
struct DemoOption {
  const char* flag;
  const char* help;
  std::function<void(Options&, const std::string&)> apply;
};

std::vector<DemoOption> demoOptions() {
  const auto number = [](double Options::*member, sc::Range range) {
    return [member, range](Options& o, const std::string& text) { o.*member = sc::parseNumberInRange(text, range); };
  };
  return {
      {"robots", "number of robots", [](Options& o, const std::string& text) {
         o.robots = static_cast<int>(sc::parseIntegerInRange(text, 1, 2'000'000'000));
       }},
      {"seconds", "simulated time [s]", number(&Options::seconds, sc::Range{0, 1e6, true, false, false})},
      {"radius-m", "robot radius [m]", number(&Options::radius_m, sc::Range::positive())},
      {"arena-m", "arena side [m] (0 = 1 m up to 1000 robots, then growing as sqrt(N / 1000))",
       number(&Options::arena_m, sc::Range::nonNegative())},
      {"sigma", "actuator noise sigma [m^2/s]", number(&Options::sigma_m2_per_s, sc::Range::nonNegative())},
      {"seed", "random seed", [](Options& o, const std::string& text) {
         o.seed = static_cast<unsigned long long>(sc::parseIntegerInRange(text, 0, std::numeric_limits<long long>::max()));
       }},
  };
}

std::string usage() {
  Options defaults;
  std::string text =
      "usage: engine_demo [--robots N] [--seconds S] [--radius-m R] [--arena-m L] [--sigma S] [--seed K] [--version]\n\n"
      "The engine alone: disc robots driven toward the arena centre by the PD tracker, so they crowd.\n"
      "Prints, every simulated second: time, mean distance to the centre, touching contacts, max\n"
      "penetration / radius, and the mean wall time per Box2D step.\n\n";
  for (const DemoOption& option : demoOptions()) {
    std::string flag = std::string("  --") + option.flag + " V";
    flag.resize(std::max<std::size_t>(flag.size() + 1, 18), ' ');
    text += flag + option.help + "\n";
  }
  return text + "\nexit codes: 0 done, 1 runtime error, 2 bad input\n";
}

// --flag V or --flag=V, each value checked like a scenario parameter (InputError names the flag,
// the value and the allowed range); --help sets *help.
Options parseOptions(int argc, char** argv, bool* help) {
  Options options;
  const std::vector<DemoOption> known = demoOptions();
  for (int i = 1; i < argc; ++i) {
    std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      *help = true;
      return options;
    }
    if (arg.rfind("--", 0) != 0) throw swarm::InputError("unexpected argument '" + arg + "'; see --help");
    std::string value;
    const auto eq = arg.find('=');
    const std::string flag = arg.substr(2, eq == std::string::npos ? std::string::npos : eq - 2);
    const auto option = std::find_if(known.begin(), known.end(), [&](const DemoOption& o) { return flag == o.flag; });
    if (option == known.end()) throw swarm::InputError("unknown option '--" + flag + "'; see --help");
    if (eq != std::string::npos) value = arg.substr(eq + 1);
    else if (i + 1 < argc) value = argv[++i];
    else throw swarm::InputError("--" + flag + " needs a value");
    try {
      option->apply(options, value);
    } catch (const swarm::InputError& error) {
      throw swarm::InputError("--" + flag + " = '" + value + "': " + error.what());
    }
  }
  if (options.arena_m <= 0.0) options.arena_m = std::max(1.0, std::sqrt(options.robots / 1000.0));
  sc::checkRobotMemory("box2d", options.robots);  // before allocating, as the scenarios do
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
  const int total = static_cast<int>(std::lround(options.seconds / substep_s));  // seconds <= 1e6: fits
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
  if (std::fflush(stdout) != 0 || std::ferror(stdout)) throw std::runtime_error("cannot write to standard output");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return sc::runProgram("engine_demo", [&] {
    for (int i = 1; i < argc; ++i)
      if (std::string(argv[i]) == "--version") {
        sc::writeToStdout(sc::versionLine("engine_demo") + "\n");
        return sc::kExitOk;
      }
    bool help = false;
    const Options options = parseOptions(argc, argv, &help);
    if (help) {
      sc::writeToStdout(usage());
      return sc::kExitOk;
    }
    return run(options);
  });
}

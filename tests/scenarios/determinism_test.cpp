// Bitwise determinism of a whole scenario: a fixed short run ends at pinned positions, in any
// build type (Release, ASan) and on every repetition. A changed hash means the numbers changed:
// intended (then update the pin and say why in the commit) or not (a bug, e.g. uninitialised
// memory, iteration over unordered containers, or time-dependent seeding).
#include <swarm/common/hash.hpp>
#include "sections.hpp"
#include <swarm/scenario/simulation.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <string>

#include "../common/thread_count_guard.hpp"

namespace swarm::scenario {
namespace {

std::uint64_t finalPositionsHash(std::string physics, int physics_regions = 1) {
  ScenarioConfig c;
  c.params<ModelParams>().plant = physics;
  setParameter(c, "physics-regions", std::to_string(physics_regions), "test");
  c.params<SwarmParams>().robots = 256;
  c.params<TimeParams>().duration_s = 1.0;
  c.params<TimeParams>().seed = 7;
  c.params<OutputParams>().quiet = true;
  Simulation simulation(c);
  const auto steps = static_cast<std::int64_t>(c.params<TimeParams>().duration_s / c.params<TimeParams>().dt_s + 0.5);
  while (simulation.state().steps < steps) simulation.advance();
  return hashArray(simulation.state().positions_m);
}

TEST(Determinism, Box2dFinalPositionsArePinned) {
  const std::uint64_t hash = finalPositionsHash("box2d");
  EXPECT_EQ(hash, finalPositionsHash("box2d")) << "two identical runs differ";
  // Re-pinned when the walls became a few diameters thick (ce299d7): robots at the walls resolve
  // their contacts against different box geometry.
  EXPECT_EQ(hash, 5180936604327624791ull) << "box2d hash is " << hash;
}

// Two Box2D worlds in strips (PartitionedWorld): its own noise streams (per robot and substep), so
// its own pin; the same for any thread count (Box2dPlantRegions.SameRunForOneAndTwoThreads).
TEST(Determinism, Box2dTwoRegionsFinalPositionsArePinned) {
  const std::uint64_t hash = finalPositionsHash("box2d", 2);
  EXPECT_EQ(hash, finalPositionsHash("box2d", 2)) << "two identical runs differ";
  EXPECT_EQ(hash, 10557800423910855992ull) << "box2d 2-region hash is " << hash;
}

TEST(Determinism, IdealFinalPositionsArePinned) {
  const std::uint64_t hash = finalPositionsHash("ideal");
  EXPECT_EQ(hash, finalPositionsHash("ideal")) << "two identical runs differ";
  // Re-pinned when speed limiting moved from std::hypot to a squared comparison (last-ulp changes),
  // and when the truncated KDE's 1-D weights became e^(-u0^2/2) e^(-u0 d)^m q[m] with the images
  // folded (each cell within ~1e-14 of the old sum; the Box2D runs, in floats, kept their pins).
  EXPECT_EQ(hash, 1817218979480225502ull) << "ideal hash is " << hash;
}

TEST(Determinism, DiffDriveFinalPositionsArePinned) {
  const std::uint64_t hash = finalPositionsHash("diff-drive");
  EXPECT_EQ(hash, finalPositionsHash("diff-drive")) << "two identical runs differ";
  EXPECT_EQ(hash, 10115488602037736289ull) << "diff-drive hash is " << hash;
}

TEST(Determinism, DoubleIntegratorFinalPositionsArePinned) {
  const std::uint64_t hash = finalPositionsHash("double-integrator");
  EXPECT_EQ(hash, finalPositionsHash("double-integrator")) << "two identical runs differ";
  // Re-pinned with the ideal run's pin (the truncated KDE's weights).
  EXPECT_EQ(hash, 6714508552204828760ull) << "double-integrator hash is " << hash;
}

// Whole runs at 1, 2 and 3 threads, compared bitwise. The pinned runs above are one chunk in every
// stage (256 robots), so they cannot see a chunking that depends on the thread count; these swarms
// are cut into several chunks in every stage that has chunks (sizes fixed by N alone,
// common/parallel.hpp), in at least one of the two cases:
//   ideal, 70,000 robots, binned KDE: 3 bin grids (32,768 robots each), PointWorld in parallel
//     (>= 65,536 robots: 5 chunks of 16,384, each with its own noise stream), sampler 5 chunks of
//     16,384, guards 2 chunks of 65,536;
//   box2d, 20,000 robots on the `large` scaling (4.42 m square, 8% area fraction), truncated KDE
//     (8 chunks, the most), PD tracker 2 chunks of 16,384, feedback-repulsion 5 chunks of 4,096,
//     sampler 2 chunks.
// Every array the state carries after the last period must be identical.
struct RunArrays {
  PointArray positions, velocities, targets, forces;
  GridField p_hat, vx, vy;
};

RunArrays runWithThreads(const ScenarioConfig& c, int periods, int threads) {
  test::ThreadCountGuard guard;
  guard.set(threads);
  Simulation simulation(c);
  for (int k = 0; k < periods; ++k) simulation.advance();
  const SimulationState& s = simulation.state();
  return {s.positions_m, s.velocities_m_per_s, s.velocity_targets_m_per_s, s.forces_N, s.p_hat, s.vx_m_per_s,
          s.vy_m_per_s};
}

void expectIdenticalForOneTwoAndThreeThreads(const ScenarioConfig& c, int periods) {
  const RunArrays one = runWithThreads(c, periods, 1);
  EXPECT_GT(one.positions.cwiseAbs().maxCoeff(), 0.0);
  for (const int threads : {2, 3}) {
    const RunArrays other = runWithThreads(c, periods, threads);
    const auto same = [&](const char* name, const auto& a, const auto& b) {
      EXPECT_TRUE(a == b) << name << " differs at " << threads << " threads: hash " << hashArray(b) << " against "
                          << hashArray(a) << " at 1 thread";
    };
    same("positions", one.positions, other.positions);
    same("velocities", one.velocities, other.velocities);
    same("velocity targets", one.targets, other.targets);
    same("forces", one.forces, other.forces);
    same("p_hat", one.p_hat, other.p_hat);
    same("vx", one.vx, other.vx);
    same("vy", one.vy, other.vy);
  }
}

TEST(ThreadCountDeterminism, Ideal70000RobotsBinnedKde) {
  ScenarioConfig c;
  c.params<OutputParams>().quiet = true;
  setParameter(c, "plant", "ideal", "test");
  setParameter(c, "robots", "70000", "test");
  setParameter(c, "kde-method", "binned", "test");
  expectIdenticalForOneTwoAndThreeThreads(c, 50);  // 1 s
}

TEST(ThreadCountDeterminism, Box2d20000RobotsTruncatedKdeAndRepulsion) {
  ScenarioConfig c;
  c.params<OutputParams>().quiet = true;
  const double side = std::sqrt(20000.0 / 1024.0);  // 4.42 m: the paper's area fraction
  setParameter(c, "robots", "20000", "test");
  setParameter(c, "arena-width", std::to_string(side), "test");
  setParameter(c, "arena-height", std::to_string(side), "test");
  setParameter(c, "alpha", std::to_string(0.03 * side * side), "test");
  setParameter(c, "bandwidth", "0.12", "test");
  setParameter(c, "target-smoothing", std::to_string(0.02 * side), "test");
  setParameter(c, "kde-method", "truncated", "test");
  setParameter(c, "controller", "feedback-repulsion", "test");
  expectIdenticalForOneTwoAndThreeThreads(c, 5);
}

}  // namespace
}  // namespace swarm::scenario

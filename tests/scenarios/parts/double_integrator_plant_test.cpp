// plant double-integrator from hand-written targets: velocity convergence (tracking lag), the noise
// calibration (free robots diffuse with sigma), the acceleration limit, frozen robots.
#include "part_test_support.hpp"

#include "../sections.hpp"

#include <swarm/engine/placement.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <utility>

namespace swarm::scenario {
namespace {

struct BuiltPlant {
  std::unique_ptr<Plant> plant;
  SwarmState state;
  std::unique_ptr<SimulationModel> model;
  std::vector<std::string> warnings;
};

// The plant as the factory builds it, robots placed uniformly.
std::unique_ptr<BuiltPlant> buildPlant(const ScenarioConfig& c) {
  auto built = std::make_unique<BuiltPlant>();
  built->model = buildModel(c, built->warnings);
  const SimulationModel& m = *built->model;
  Rng placement(3);
  const PointArray start = engine::samplePointsFromCells(m.arena, GridField::Ones(m.grid.ny, m.grid.nx), m.robots, placement);
  built->plant = scenario::buildPlant(c, m, start, built->state, built->warnings);
  return built;
}

ScenarioConfig diConfig(int robots, double sigma, double arena_m) {
  ScenarioConfig c;
  c.params<ModelParams>().plant = "double-integrator";
  c.params<SwarmParams>().robots = robots;
  c.params<ModelParams>().sigma_m2_per_s = sigma;
  c.params<ArenaParams>().width_m = c.params<ArenaParams>().height_m = arena_m;
  c.params<DensityKernelParams>().bandwidth_m = 0.045 * arena_m;  // the model's estimator stays valid on any arena
  c.params<TimeParams>().seed = 5;
  return c;
}

// From rest toward a constant target: V = v (1 - (1 - (k + c) h)^n), within 5% after
// ln(20) / (k + c) = 0.27 s at the defaults (k = 10, c = 1 1/s), not before.
TEST(DoubleIntegratorPlant, VelocityConvergesWithTheTrackerLag) {
  auto p = buildPlant(diConfig(3, 0.0, 1.0));
  PointArray targets(3, 2);
  targets << 0.1, 0.0, 0.0, -0.05, 0.02, 0.02;
  test::RecordingTimer timer;
  const double lambda = 11.0, h = 0.02 / 4;
  for (int period = 1; period <= 20; ++period) {
    p->plant->step(targets, 0.02, p->state, timer);
    const double expected = 1.0 - std::pow(1.0 - lambda * h, 4 * period);  // fraction of the target reached
    for (int i = 0; i < 3; ++i)
      EXPECT_NEAR(p->state.velocities_m_per_s.row(i).norm() / targets.row(i).norm(), expected, 1e-9);
    const double relative_error = (p->state.velocities_m_per_s.row(0) - targets.row(0)).norm() / 0.1;
    if (period * 0.02 < 0.25) {
      EXPECT_GT(relative_error, 0.05) << period;
    } else if (period * 0.02 >= 0.3) {
      EXPECT_LT(relative_error, 0.05) << period;
    }
  }
}

TEST(DoubleIntegratorPlant, AccelerationIsLimited) {
  ScenarioConfig c = diConfig(1, 0.0, 1.0);
  setParameter(c, "di-max-accel", "0.5", "test");
  auto p = buildPlant(c);
  PointArray target(1, 2);
  target << 0.5, 0.0;  // asks for u = 11 * 0.5 = 5.5 m/s^2
  test::RecordingTimer timer;
  p->plant->step(target, 0.02, p->state, timer);
  EXPECT_NEAR(p->state.forces_N(0, 0), c.params<SwarmParams>().mass_kg * 0.5, 1e-12);
  double limited = 0.0;
  p->plant->metricValues(&limited);
  EXPECT_EQ(limited, 1.0);
}

// Free robots held at rest: the velocity is an Ornstein-Uhlenbeck process of rate k + c, so over a
// window t (after a warm-up) MSD = 4 sigma (t - (1 - exp(-(k+c) t)) / (k + c)).
TEST(DoubleIntegratorPlant, FreeRobotsDiffuseWithSigma) {
  const double sigma = 5e-4, window_s = 4.0;
  auto p = buildPlant(diConfig(3000, sigma, 20.0));
  const PointArray still = PointArray::Zero(3000, 2);
  test::RecordingTimer timer;
  for (int k = 0; k < 25; ++k) p->plant->step(still, 0.02, p->state, timer);
  const PointArray x0 = p->state.positions_m;
  for (int k = 0; k < 200; ++k) p->plant->step(still, 0.02, p->state, timer);
  const double msd = (p->state.positions_m - x0).rowwise().squaredNorm().mean();
  const double lambda = 11.0;
  const double expected = 4.0 * sigma * (window_s - (1.0 - std::exp(-lambda * window_s)) / lambda);
  std::printf("double integrator: MSD / (4 sigma t) = %.3f, MSD / OU expectation = %.3f\n", msd / (4 * sigma * window_s),
              msd / expected);
  EXPECT_NEAR(msd / (4.0 * sigma * window_s), 1.0, 0.10);
  EXPECT_NEAR(msd / expected, 1.0, 0.06);  // 3,000 robots: sampling error 1.8%
}

TEST(DoubleIntegratorPlant, FrozenRobotStopsAndWallsReflect) {
  auto p = buildPlant(diConfig(2, 0.0, 1.0));
  p->state.positions_m << 0.5, 0.5, 0.99, 0.5;
  PointArray targets(2, 2);
  targets << 0.1, 0.0, 0.5, 0.0;
  test::RecordingTimer timer;
  p->plant->step(targets, 0.02, p->state, timer);
  p->plant->freezeRobot(0);
  const Vec2 frozen_at = p->state.positions_m.row(0).transpose();
  for (int k = 0; k < 50; ++k) p->plant->step(targets, 0.02, p->state, timer);
  EXPECT_EQ(p->state.positions_m.row(0).transpose(), frozen_at);
  EXPECT_EQ(p->state.velocities_m_per_s.row(0).norm(), 0.0);
  EXPECT_LE(p->state.positions_m(1, 0), 1.0);
  EXPECT_GE(p->state.positions_m(1, 0), 0.0);
  EXPECT_THROW(p->plant->freezeRobot(2), ContractError);
}

// Issue 25: at the default di-max-accel = 2 m/s^2 the tracker's answer to the noise is clipped in 2.9%
// of the substeps, and free robots diffused at 1.04-1.05 of sigma. The plant warns below the limit
// that keeps the clipping under 0.1% (2.8 m/s^2 here), and that limit is where the excess goes:
// the same noise (one seed) with and without a limit.
TEST(DoubleIntegratorPlant, ClippedNoiseDiffusesFasterAndTheWarningSaysWhere) {
  const auto msd = [](const std::string& max_accel) {
    ScenarioConfig c = diConfig(3000, 5e-4, 20.0);
    setParameter(c, "di-max-accel", max_accel, "test");
    auto p = buildPlant(c);
    const PointArray still = PointArray::Zero(3000, 2);
    test::RecordingTimer timer;
    for (int k = 0; k < 25; ++k) p->plant->step(still, 0.02, p->state, timer);
    const PointArray x0 = p->state.positions_m;
    for (int k = 0; k < 200; ++k) p->plant->step(still, 0.02, p->state, timer);
    std::string warned;
    for (const auto& w : p->warnings) warned += w;
    return std::pair{(p->state.positions_m - x0).rowwise().squaredNorm().mean(), warned};
  };
  const auto [unlimited, unlimited_warning] = msd("inf");
  const auto [clipped, clipped_warning] = msd("2");
  const auto [edge, edge_warning] = msd("2.8");
  std::printf("double integrator: MSD at di-max-accel 2 / inf = %.4f, 2.8 / inf = %.4f\n", clipped / unlimited,
              edge / unlimited);
  EXPECT_GT(clipped / unlimited, 1.02);
  EXPECT_LT(edge / unlimited, 1.01);
  EXPECT_NE(clipped_warning.find("clips the tracker's answer to the noise"), std::string::npos) << clipped_warning;
  EXPECT_EQ(edge_warning.find("clips"), std::string::npos) << edge_warning;
  EXPECT_EQ(unlimited_warning.find("clips"), std::string::npos) << unlimited_warning;
}

}  // namespace
}  // namespace swarm::scenario

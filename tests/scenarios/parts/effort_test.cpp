// behaviour effort (scenarios/parts/effort.cpp): without noise, ideal robots move exactly by their
// commanded velocity for one period, so the commanded path length and integrated squared speed are
// the realised ones: sum |x_k+1 - x_k| and sum |x_k+1 - x_k|^2 / dt per robot, counted here by hand.
#include "part_test_support.hpp"

#include "../sections.hpp"

#include <gtest/gtest.h>

namespace swarm::scenario {
namespace {

TEST(EffortMeter, IsThePathTheIdealRobotsTravelledWithoutNoise) {
  ScenarioConfig c;
  setParameters(c, {{"plant", "ideal"}, {"robots", "200"}, {"sigma", "0"}, {"duration", "3"}, {"quiet", "true"}});
  Simulation simulation(c);
  const double dt = simulation.model().dt_s;
  const Eigen::Index n = simulation.state().positions_m.rows();
  double length = 0.0, squared = 0.0;
  for (int k = 0; k < 100; ++k) {
    const PointArray before = simulation.state().positions_m;
    simulation.advance();
    const PointArray step = simulation.state().positions_m - before;
    for (Eigen::Index i = 0; i < n; ++i) {
      length += step.row(i).norm() / static_cast<double>(n);
      squared += step.row(i).squaredNorm() / (dt * static_cast<double>(n));
    }
  }
  ASSERT_GT(length, 0.01) << "the robots moved";
  EXPECT_NEAR(test::partMetric(simulation, "path_length_m"), length, 1e-9 * length);
  EXPECT_NEAR(test::partMetric(simulation, "effort_m2_per_s"), squared, 1e-9 * squared);
  const std::string summary = test::partSummaries(simulation);
  EXPECT_NEAR(*findJsonNumber(summary, "path_length_mean_m"), length, 1e-9 * length);
}

}  // namespace
}  // namespace swarm::scenario

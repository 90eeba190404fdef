// controller assignment (scenarios/parts/assignment_controller.cpp) on robots. The solver's
// optimality is checked against an independent exact solver in control/assignment_test.cpp and against
// POT's ot.emd2 in python/tests/test_baselines.py; here: robots that reach stratified goals match p*'s
// bin masses better than N independent samples can, failures make the survivors share p*, and runs
// are bitwise the same for any thread count.
#include "part_test_support.hpp"

#include <swarm/common/hash.hpp>
#include "../sections.hpp"

#include <gtest/gtest.h>

#include "../../common/input_error_text.hpp"
#include "../../common/thread_count_guard.hpp"

#include <cmath>

namespace swarm::scenario {
namespace {

ScenarioConfig assignToTransportTarget(int robots, const std::string& sampling) {
  ScenarioConfig c;
  setParameters(c, {{"controller", "assignment"},
                    {"plant", "ideal"},
                    {"robots", std::to_string(robots)},
                    {"sigma", "0"},
                    {"assignment-goals", sampling},
                    {"duration", "20"},
                    {"quiet", "true"}});
  return c;
}

double finalHellinger(Simulation& simulation) {
  for (std::int64_t k = 0; k < simulation.model().controlPeriods(); ++k) simulation.advance();
  return test::binHellinger(simulation, simulation.state().positions_m, 8);
}

// N independent robots of theta leave E H^2 = (K - 1) / (8 N) (the multinomial floor); stratified
// goals give each grid cell the floor or ceiling of its share, so the robots that reach them beat it.
// Over seeds 1-4: stratified 0.70-0.80 of the floor, independent 0.95-1.20 (docs/testing.md).
TEST(AssignmentController, RobotsOnStratifiedGoalsBeatTheSamplingFloor) {
  const int n = 1000;
  const double floor = std::sqrt(63.0 / (8.0 * n));
  Simulation stratified(assignToTransportTarget(n, "stratified"));
  Simulation independent(assignToTransportTarget(n, "independent"));
  const double h_stratified = finalHellinger(stratified), h_independent = finalHellinger(independent);
  RecordProperty("hellinger_stratified", std::to_string(h_stratified));
  RecordProperty("hellinger_independent", std::to_string(h_independent));
  EXPECT_LT(h_stratified, 0.85 * floor);
  EXPECT_GT(h_independent, 0.85 * floor) << "independent goals carry the sampling error";
  EXPECT_LT(h_independent, 1.6 * floor);
  EXPECT_LT(test::partMetric(stratified, "goal_distance_rms_m"), 0.005) << "every robot reached its goal";
  const std::string summary = test::partSummaries(stratified);
  EXPECT_LT(*findJsonNumber(summary, "cost_last_m2"), 1e-2 * *findJsonNumber(summary, "cost_first_m2"));
  EXPECT_LE(*findJsonNumber(summary, "optimality_gap_bound_m2"), 1e-9 * *findJsonNumber(summary, "cost_first_m2"));
  EXPECT_EQ(*findJsonNumber(summary, "assignments"), 11.0) << "at t = 0, 2, ..., 20 s (the last for a next period)";
}

TEST(AssignmentController, SurvivorsOfAFailureShareTheTarget) {
  ScenarioConfig c = assignToTransportTarget(600, "stratified");
  setParameters(c, {{"fail-fraction", "0.3"}, {"fail-time", "5"}, {"fail-mode", "vanish"}, {"duration", "15"}});
  Simulation simulation(c);
  for (std::int64_t k = 0; k < simulation.model().controlPeriods(); ++k) simulation.advance();
  const std::string summary = test::partSummaries(simulation);
  EXPECT_EQ(*findJsonNumber(summary, "goal_draws"), 2.0) << "the goals are drawn again for the survivors";
  EXPECT_LT(test::partMetric(simulation, "goal_distance_rms_m"), 0.005);
  PointArray survivors(0, 2);
  for (Eigen::Index i = 0; i < simulation.state().positions_m.rows(); ++i)
    if (simulation.state().responsive[static_cast<std::size_t>(i)]) {
      survivors.conservativeResize(survivors.rows() + 1, 2);
      survivors.row(survivors.rows() - 1) = simulation.state().positions_m.row(i);
    }
  ASSERT_EQ(survivors.rows(), 420);
  EXPECT_LT(test::binHellinger(simulation, survivors, 8), 0.85 * std::sqrt(63.0 / (8.0 * 420)));
}

TEST(AssignmentController, RunsAreBitwiseTheSameForAnyThreadCount) {
  std::vector<std::uint64_t> hashes;
  for (const int threads : {1, 2, 5}) {
    swarm::test::ThreadCountGuard guard;
    guard.set(threads);
    ScenarioConfig c = assignToTransportTarget(1500, "stratified");
    setParameters(c, {{"sigma", "0.0005"}, {"assignment-period", "0.5"}});
    Simulation simulation(c);
    for (int k = 0; k < 60; ++k) simulation.advance();
    hashes.push_back(hashArray(simulation.state().positions_m));
  }
  EXPECT_EQ(hashes[0], hashes[1]);
  EXPECT_EQ(hashes[0], hashes[2]);
}

TEST(AssignmentController, RefusesBadParametersByName) {
  ScenarioConfig c = assignToTransportTarget(100, "stratified");
  EXPECT_NE(swarm::test::inputErrorText([&] { setParameter(c, "assignment-goals", "grid", "test"); })
                .find("assignment-goals"),
            std::string::npos);
  setParameters(c, {{"assignment-period", "0.001"}});
  const std::string error = swarm::test::inputErrorText([&] { Simulation s(c); });
  EXPECT_NE(error.find("assignment-period = 0.001"), std::string::npos) << error;
}

}  // namespace
}  // namespace swarm::scenario

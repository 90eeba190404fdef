// The scenario suite's semantics (docs/scenarios.md): packing check and cap, failures, relay
// switches, mixed proportions, obstacle layouts, recovery report.
#include "sections.hpp"
#include <swarm/scenario/outputs.hpp>
#include <swarm/scenario/simulation.hpp>

#include <gtest/gtest.h>

#include <cmath>

namespace swarm::scenario {
namespace {

ScenarioConfig small(std::string physics, int robots = 200) {
  ScenarioConfig c;
  c.params<ModelParams>().plant = physics;
  c.params<SwarmParams>().robots = robots;
  c.params<TimeParams>().duration_s = 1.0;
  c.params<OutputParams>().quiet = true;
  return c;
}

bool hasWarning(const Simulation& s, const std::string& text) {
  for (const auto& w : s.warnings())
    if (w.find(text) != std::string::npos) return true;
  return false;
}

TEST(Crowding, WarnsForAnInfeasibleTargetOnly) {
  ScenarioConfig c = small("box2d", 1024);
  c.params<SwarmParams>().radius_m = 0.01;  // the crowding defaults: two blobs ask for ~2.5x the packing limit
  Simulation crowded(c);
  EXPECT_FALSE(crowded.model().packing.feasible);
  EXPECT_TRUE(hasWarning(crowded, "infeasible target")) << "no packing warning";
  EXPECT_TRUE(hasWarning(crowded, "0.9069"));
  c.params<SwarmParams>().radius_m = 0.005;  // the paper's robots fit
  Simulation paper(c);
  EXPECT_TRUE(paper.model().packing.feasible);
  EXPECT_FALSE(hasWarning(paper, "infeasible target"));
}

TEST(Crowding, FeasibleTargetIsCappedAtThePackingLimitWithMassOne) {
  ScenarioConfig c = small("box2d", 1024);
  c.params<SwarmParams>().radius_m = 0.01;
  c.params<TargetParams>().feasible = true;
  Simulation simulation(c);
  const auto& m = simulation.model();
  // By hand: 1024 discs of 10 mm cover 1024 pi 0.01^2 = 0.32169909 m^2; 0.9069 / 0.32169909 = 2.8190941 /m^2.
  const double cap = 2.8190941;
  EXPECT_NEAR(m.packing.cap_density_per_m2, cap, 1e-7);
  EXPECT_LE(m.p_star.maxCoeff(), cap * (1 + 1e-12));
  EXPECT_NEAR(control::integrate(m.grid, m.p_star), 1.0, 1e-12);
  EXPECT_GT(m.p_star_uncapped.maxCoeff(), 2.0 * cap);
  EXPECT_EQ(simulation.state().p_star, m.p_star);  // the controller tracks the capped one
}

// Runs until the failure has happened and then 0.4 s more; returns the failed robots' positions
// at the failure and at the end.
std::pair<PointArray, PointArray> failedPositions(Simulation& simulation) {
  const FailureBehaviour& failures = *simulation.behaviour<FailureBehaviour>();
  while (!failures.happened()) simulation.advance();
  const auto& failing = failures.failingRobots();
  PointArray at_failure(static_cast<Eigen::Index>(failing.size()), 2), at_end = at_failure;
  for (std::size_t k = 0; k < failing.size(); ++k) at_failure.row(static_cast<Eigen::Index>(k)) = simulation.state().positions_m.row(failing[k]);
  for (int step = 0; step < 20; ++step) simulation.advance();
  for (std::size_t k = 0; k < failing.size(); ++k) at_end.row(static_cast<Eigen::Index>(k)) = simulation.state().positions_m.row(failing[k]);
  return {at_failure, at_end};
}

TEST(Failures, FailedRobotsStopInBothPhysicsModes) {
  for (const std::string physics : {"ideal", "box2d"}) {
    ScenarioConfig c = small(physics);
    c.params<FailureParams>().fail_fraction = 0.25;
    c.params<FailureParams>().fail_time_s = 0.2;
    Simulation simulation(c);
    ASSERT_NE(simulation.behaviour<FailureBehaviour>(), nullptr);
    EXPECT_EQ(simulation.behaviour<FailureBehaviour>()->failingRobots().size(), 50u);
    const auto [at_failure, at_end] = failedPositions(simulation);
    EXPECT_NEAR(simulation.state().time_s, 0.6, 1e-9);
    EXPECT_LT((at_end - at_failure).cwiseAbs().maxCoeff(), 1e-9) << "failed robots moved";
    for (const int i : simulation.behaviour<FailureBehaviour>()->failingRobots())
      EXPECT_EQ(simulation.state().velocity_targets_m_per_s.row(i).norm(), 0.0);
    // The others still move.
    EXPECT_GT(simulation.state().velocities_m_per_s.rowwise().norm().maxCoeff(), 0.0);
  }
}

// p_hat against a fresh KDE of the given robots.
double estimateMismatch(const Simulation& simulation, bool only_responsive) {
  const auto& m = simulation.model();
  const auto& s = simulation.state();
  PointArray counted(s.positions_m.rows(), 2);
  Eigen::Index n = 0;
  for (Eigen::Index i = 0; i < s.positions_m.rows(); ++i)
    if (!only_responsive || s.responsive[static_cast<std::size_t>(i)] != 0) counted.row(n++) = s.positions_m.row(i);
  counted.conservativeResize(n, 2);
  control::KernelDensityEstimator kde(m.grid, DensityKernelParams{}.bandwidth_m, static_cast<int>(s.positions_m.rows()));
  GridField expected;
  kde.estimate(counted, expected);
  return (expected - s.p_hat).cwiseAbs().maxCoeff() / expected.maxCoeff();
}

TEST(Failures, EstimateFollowsTheFailMode) {
  for (const FailMode mode : {FailMode::Vanish, FailMode::Obstacle}) {
    ScenarioConfig c = small("box2d");
    c.params<FailureParams>().fail_fraction = 0.3;
    c.params<FailureParams>().fail_time_s = 0.1;
    c.params<FailureParams>().fail_mode = mode;
    Simulation simulation(c);
    for (int step = 0; step < 10; ++step) simulation.advance();
    ASSERT_TRUE(simulation.behaviour<FailureBehaviour>()->happened());
    const bool vanish = mode == FailMode::Vanish;
    EXPECT_EQ(simulation.behaviour<FailureBehaviour>()->countedInEstimate(), vanish ? 140 : 200);
    EXPECT_LT(estimateMismatch(simulation, vanish), 1e-9);   // the chosen semantics
    EXPECT_GT(estimateMismatch(simulation, !vanish), 1e-3);  // and not the other
  }
}

TEST(Relay, TargetSwitchesAtTheSwitchTimes) {
  ScenarioConfig c = small("ideal");
  setParameters(c, {{"target-schedule", "relay"}, {"targets", "two-blobs@0,ring@0.2,cosine:1,0,0.5@0.3"}});
  Simulation simulation(c);
  const auto& m = simulation.model();
  const control::TargetOptions options = m.targetOptions();
  const GridField blobs = control::makeTargetDensity("two-blobs", m.grid, m.obstacle_mask, options);
  const GridField ring = control::makeTargetDensity("ring", m.grid, m.obstacle_mask, options);
  const GridField cosine = control::makeTargetDensity("cosine:1,0,0.5", m.grid, m.obstacle_mask, options);
  for (int step = 0; step <= 20; ++step) {
    if (step > 0) simulation.advance();
    const double t = simulation.state().time_s;
    const GridField& expected = t < 0.2 - 1e-9 ? blobs : (t < 0.3 - 1e-9 ? ring : cosine);
    EXPECT_EQ(simulation.state().p_star, expected) << "t = " << t;
    EXPECT_NEAR(simulation.state().l2_error, control::l2Distance(m.grid, simulation.state().p_hat, expected), 1e-12);
  }
}

TEST(Relay, MovingBlobMovesAndKeepsMassOne) {
  ScenarioConfig c = small("ideal");
  setParameters(c, {{"target-schedule", "moving-blob"}, {"moving-blob-period", "2"}});
  Simulation simulation(c);
  const GridField start = simulation.state().p_star;
  for (int step = 0; step < 25; ++step) simulation.advance();  // a quarter turn
  const auto& p = simulation.state().p_star;
  EXPECT_NEAR(control::integrate(simulation.model().grid, p), 1.0, 1e-12);
  Eigen::Index r0, c0, r1, c1;
  start.maxCoeff(&r0, &c0);
  p.maxCoeff(&r1, &c1);
  EXPECT_GT(c0, 50);  // starts right of the centre (angle 0) ...
  EXPECT_GT(r1, 50);  // ... a quarter turn later it is above it
  EXPECT_NEAR(static_cast<double>(c1), 31.5, 1.0);
  // Floored as every target: never below target-floor / area, and exactly there far from the blob.
  const double floor = c.params<TargetParams>().floor_fraction / 1.0;
  EXPECT_GE(p.minCoeff(), floor * (1.0 - 1e-12));
  EXPECT_NEAR(p.minCoeff(), floor, 1e-9 * floor);
}

TEST(Mixed, TwoRadiiInTheGivenProportion) {
  ScenarioConfig c = small("box2d", 400);
  c.params<SwarmParams>().fraction_b = 0.25;
  c.params<SwarmParams>().radius_b_m = 0.01;
  c.params<SwarmParams>().mass_b_kg = 0.04;
  Simulation simulation(c);
  const auto& m = simulation.model();
  const int big = static_cast<int>((m.radius_m.array() == 0.01).count());
  const int small_count = static_cast<int>((m.radius_m.array() == 0.005).count());
  EXPECT_EQ(big, 100);
  EXPECT_EQ(small_count, 300);
  EXPECT_EQ(m.robots_b, 100);
  for (int i = 0; i < 400; ++i) {
    EXPECT_EQ(m.world.robots[static_cast<std::size_t>(i)].radius_m, m.radius_m(i));
    EXPECT_EQ(m.mass_kg(i), m.radius_m(i) == 0.01 ? 0.04 : 0.01);
  }
  // Evenly spread over the indices: every block of 40 holds 10.
  for (int block = 0; block < 10; ++block)
    EXPECT_EQ((m.radius_m.segment(block * 40, 40).array() == 0.01).count(), 10);
}

// The packing check counts each robot's own disc: by hand, 300 robots of 5 mm and 100 of 10 mm cover
// pi (300 * 0.005^2 + 100 * 0.01^2) = pi 0.0175 = 0.054977871 m^2, so the cap is 0.9069 / 0.054977871
// = 16.495728 /m^2 (with every robot at 5 mm it would be 28.87, at 10 mm 7.22). Tolerance: the last
// printed digit.
TEST(Mixed, PackingCountsTheDiscAreaOfBothTypes) {
  ScenarioConfig c = small("box2d", 400);
  c.params<SwarmParams>().fraction_b = 0.25;
  c.params<SwarmParams>().radius_b_m = 0.01;
  c.params<SwarmParams>().mass_b_kg = 0.04;
  Simulation simulation(c);
  const auto& m = simulation.model();
  ASSERT_EQ(m.robots_b, 100);
  EXPECT_NEAR(m.packing.cap_density_per_m2, 16.495728, 1e-6);
  EXPECT_NEAR(m.packing.required_area_fraction / m.p_star_uncapped.maxCoeff(), 0.054977871, 1e-9);
}

TEST(Obstacles, GapWallLeavesThreeGapsAndPillarsAreStaggered) {
  ScenarioConfig c;
  c.params<ObstacleParams>().layout = "gap-wall";
  engine::WorldDescription world;
  world.obstacles = makeObstacles(c.params<ObstacleParams>(), engine::Arena{});
  EXPECT_EQ(world.obstacles.size(), 4u);
  for (const double y : {0.25, 0.5, 0.75}) EXPECT_FALSE(engine::isInsideAnyObstacle(world, Vec2(0.5, y)));
  for (const double y : {0.1, 0.4, 0.6, 0.9}) EXPECT_TRUE(engine::isInsideAnyObstacle(world, Vec2(0.5, y)));
  EXPECT_FALSE(engine::isInsideAnyObstacle(world, Vec2(0.5, 0.25 + 0.029)));
  c.params<ObstacleParams>().layout = "pillars";
  EXPECT_EQ(makeObstacles(c.params<ObstacleParams>(), engine::Arena{}).size(), 11u);
  c.params<ObstacleParams>().layout = "none";
  EXPECT_TRUE(makeObstacles(c.params<ObstacleParams>(), engine::Arena{}).empty());
}

TEST(Obstacles, RobotsPushedIntoAWallAreStuck) {
  ScenarioConfig c = small("box2d", 300);
  c.params<SwarmParams>().initial = "left";
  setParameter(c, "target", "right", "test");
  c.params<ObstacleParams>().gap_width_m = 0.011;  // barely wider than a robot: the wall holds the swarm back
  c.params<ModelParams>().sigma_m2_per_s = 0.0;
  c.params<PaperLawParams>().alpha_m2_per_s = 0.3;
  c.params<ObstacleParams>().layout = "gap-wall";
  Simulation simulation(c);
  const StuckCounter& stuck = *simulation.behaviour<StuckCounter>();
  EXPECT_EQ(stuck.stuckCount(), 0);
  int most = 0;
  for (int step = 0; step < 200; ++step) {
    simulation.advance();
    most = std::max(most, stuck.stuckCount());
    if (simulation.state().time_s < 1.0 - 1e-9) {
      EXPECT_EQ(stuck.stuckCount(), 0);  // needs 1 s
    }
  }
  EXPECT_GT(most, 10);
}

TEST(Recovery, BeforePeakFinalAndRecoveryTime) {
  const std::vector<double> t = {0, 1, 2, 3, 4, 5, 6};
  const std::vector<double> e = {1.0, 0.5, 0.4, 0.9, 0.6, 0.45, 0.3};
  const RecoveryReport r = measureRecovery(t, e, 2.5);
  EXPECT_DOUBLE_EQ(r.l2_before, 0.4);
  EXPECT_DOUBLE_EQ(r.l2_peak_after, 0.9);
  EXPECT_DOUBLE_EQ(r.peak_time_s, 3.0);
  EXPECT_DOUBLE_EQ(r.l2_final, 0.3);
  ASSERT_TRUE(r.recovery_time_s.has_value());
  EXPECT_DOUBLE_EQ(*r.recovery_time_s, 2.5);  // 0.45 <= 1.2 * 0.4 at t = 5
  EXPECT_FALSE(measureRecovery(t, {1, 1, 0.1, 1, 1, 1, 1}, 2.5).recovery_time_s.has_value());
  EXPECT_EQ(measureRecovery(t, {1, 1, 0.4, 0.45, 0.42, 0.4, 0.4}, 2.5).recovery_time_s, 0.0);  // stayed within 1.2x
}

TEST(SummaryNumbers, FindsNestedKeysAndRejectsNull) {
  const std::string json = "{\n  \"a\": 1.5,\n  \"packing\": {\n    \"b\": -2e-3\n  },\n  \"c\": null\n}";
  EXPECT_EQ(findJsonNumber(json, "a"), 1.5);
  EXPECT_EQ(findJsonNumber(json, "b"), -2e-3);
  EXPECT_FALSE(findJsonNumber(json, "c").has_value());
  EXPECT_FALSE(findJsonNumber(json, "d").has_value());
}

// Issue 17: a run in which no robot failed reported a peak of 0 after the failure; there is none.
TEST(Failures, NoFailureWithinTheRunHasNoPeak) {
  ScenarioConfig c = small("ideal");
  c.params<FailureParams>().fail_fraction = 0.3;
  c.params<FailureParams>().fail_time_s = 5.0;  // after the end
  Simulation simulation(c);
  for (int step = 0; step < 10; ++step) simulation.advance();
  const FailureBehaviour& failures = *simulation.behaviour<FailureBehaviour>();
  ASSERT_FALSE(failures.happened());
  JsonObject summary;
  failures.writeSummary(summary, RunHistory{{0.0, 0.1}, {1.0, 0.9}});
  EXPECT_NE(summary.str().find("\"l2_error_peak_after\": null"), std::string::npos) << summary.str();
  EXPECT_NE(summary.str().find("\"peak_time_s\": null"), std::string::npos) << summary.str();
  EXPECT_TRUE(std::isnan(measureRecovery({0.0, 1.0}, {1.0, 0.5}, 2.0).l2_peak_after));  // no sample after it
}

// Issue 17: limited_fraction counted robots that had failed (their targets are zero).
TEST(Failures, NoRobotIsLimitedOnceEveryRobotHasVanished) {
  for (const std::string physics : {"ideal", "box2d"}) {
    ScenarioConfig c = small(physics);
    c.params<ModelParams>().max_speed_m_per_s = 0.001;  // every target is limited while robots respond
    c.params<FailureParams>().fail_fraction = 1.0;
    c.params<FailureParams>().fail_time_s = 0.1;
    c.params<FailureParams>().fail_mode = FailMode::Vanish;
    Simulation simulation(c);
    EXPECT_GT(simulation.state().limited_count, 100) << physics;
    for (int step = 0; step < 10; ++step) simulation.advance();
    ASSERT_TRUE(simulation.behaviour<FailureBehaviour>()->happened());
    EXPECT_EQ(simulation.state().limited_count, 0) << physics;
  }
}

// Issue 25: with every robot vanished, p_hat became the uniform density and metrics said mass 1 as
// if the swarm were estimated. It is said plainly, and marked in metrics and the summary.
TEST(Failures, AnEstimateWithoutRobotsIsNamedAndMarked) {
  ScenarioConfig c = small("ideal");
  c.params<FailureParams>().fail_fraction = 1.0;
  c.params<FailureParams>().fail_time_s = 0.1;
  c.params<FailureParams>().fail_mode = FailMode::Vanish;
  Simulation simulation(c);
  const FailureBehaviour& failures = *simulation.behaviour<FailureBehaviour>();
  ASSERT_EQ(failures.metricColumns(), std::vector<std::string>{"robots_in_estimate"});
  double in_estimate = -1.0;
  failures.metricValues(&in_estimate);
  EXPECT_EQ(in_estimate, 200.0);
  EXPECT_FALSE(hasWarning(simulation, "no robot is left in the density estimate"));
  for (int step = 0; step < 10; ++step) simulation.advance();
  failures.metricValues(&in_estimate);
  EXPECT_EQ(in_estimate, 0.0);
  EXPECT_TRUE(hasWarning(simulation, "no robot is left in the density estimate from t = 0.1 s"));
  EXPECT_NEAR(simulation.state().mass, 1.0, 1e-9);  // the placeholder's, as the warning says
  JsonObject summary;
  failures.writeSummary(summary, RunHistory{{0.0, 0.2}, {1.0, 0.9}});
  EXPECT_NE(summary.str().find("\"estimate_without_robots\": true"), std::string::npos) << summary.str();
}

// Issue 25: fail-fraction 1e-9 failed no robot with no warning and no failure block.
TEST(Failures, AFractionOfNoRobotStillWritesItsBlock) {
  ScenarioConfig c = small("ideal");
  c.params<FailureParams>().fail_fraction = 1e-9;
  c.params<FailureParams>().fail_time_s = 0.1;
  Simulation simulation(c);
  EXPECT_TRUE(hasWarning(simulation, "rounds to 0 robots"));
  for (int step = 0; step < 10; ++step) simulation.advance();
  const FailureBehaviour* failures = simulation.behaviour<FailureBehaviour>();
  ASSERT_NE(failures, nullptr);
  EXPECT_FALSE(failures->happened());
  JsonObject summary;
  failures->writeSummary(summary, RunHistory{{0.0, 0.2}, {1.0, 0.9}});
  EXPECT_NE(summary.str().find("\"failed_robots\": 0"), std::string::npos) << summary.str();
}

// Issue 17: point robots went through obstacles (only a warning said so); they are held by them.
TEST(Obstacles, PointRobotsStayOutOfObstacles) {
  ScenarioConfig c = small("ideal", 2000);
  c.params<ObstacleParams>().layout = "pillars";
  c.params<ModelParams>().sigma_m2_per_s = 0.002;  // they try hard
  Simulation simulation(c);
  EXPECT_FALSE(hasWarning(simulation, "ignores obstacles"));
  const auto inside = [&] {
    int count = 0;
    const PointArray& p = simulation.state().positions_m;
    for (Eigen::Index i = 0; i < p.rows(); ++i) count += engine::isInsideAnyObstacle(simulation.model().world, p.row(i).transpose());
    return count;
  };
  EXPECT_EQ(inside(), 0);
  for (int step = 0; step < 50; ++step) {
    simulation.advance();
    ASSERT_EQ(inside(), 0) << "at step " << step;
  }
}

}  // namespace
}  // namespace swarm::scenario

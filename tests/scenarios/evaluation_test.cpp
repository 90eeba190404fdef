// The estimator-independent metrics: overlaps by position against brute force, the reference L2
// against an independent KDE, and runs with and without the metrics bitwise the same.
#include <swarm/scenario/evaluation.hpp>

#include <swarm/common/hash.hpp>
#include <swarm/common/parallel.hpp>
#include <swarm/common/rng.hpp>
#include <swarm/control/grid.hpp>
#include <swarm/control/kde.hpp>
#include "sections.hpp"
#include <swarm/scenario/outputs.hpp>
#include <swarm/scenario/simulation.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "../control/alloc_counter.hpp"

namespace swarm::scenario {
namespace {

// A crowded arena with mixed radii and one obstacle of each kind, robots placed at random so that
// many discs overlap each other, the walls and the obstacles.
engine::WorldDescription crowdedWorld(int n, std::uint64_t seed, PointArray& positions) {
  engine::WorldDescription world;
  world.arena = {1.5, 1.0};
  world.obstacles.push_back(engine::CircleObstacle{Vec2(0.4, 0.5), 0.12});
  world.obstacles.push_back(engine::BoxObstacle{Vec2(1.0, 0.3), Vec2(0.15, 0.05), 0.6});
  world.obstacles.push_back(engine::PolygonObstacle{{Vec2(1.1, 0.7), Vec2(1.3, 0.75), Vec2(1.2, 0.9)}});
  Rng rng(seed);
  positions.resize(n, 2);
  for (int i = 0; i < n; ++i) {
    engine::RobotBody body;
    body.radius_m = 0.004 + 0.006 * rng.uniform();
    world.robots.push_back(body);
    positions(i, 0) = world.arena.width_m * rng.uniform();
    positions(i, 1) = world.arena.height_m * rng.uniform();
  }
  return world;
}

TEST(OverlapCounter, AgreesWithBruteForce) {
  for (const std::uint64_t seed : {1u, 2u, 3u}) {
    PointArray x;
    const engine::WorldDescription world = crowdedWorld(3000, seed, x);
    OverlapCounter counter(world, 3000);
    const OverlapStats fast = counter.measure(x);
    const OverlapStats reference = measureOverlapsBruteForce(world, x);
    EXPECT_GT(reference.robot_pairs, 100) << "the test needs many overlapping pairs";
    EXPECT_GT(reference.contacts, reference.robot_pairs) << "and walls and obstacles touched";
    EXPECT_EQ(fast.robot_pairs, reference.robot_pairs) << seed;
    EXPECT_EQ(fast.contacts, reference.contacts) << seed;
    EXPECT_DOUBLE_EQ(fast.max_overlap_m, reference.max_overlap_m) << seed;
  }
}

TEST(OverlapCounter, CountsByHandAndAllocatesNothing) {
  engine::WorldDescription world;
  world.arena = {1.0, 1.0};
  world.obstacles.push_back(engine::CircleObstacle{Vec2(0.8, 0.8), 0.1});
  world.robots.assign(5, engine::RobotBody{});  // r = 5 mm
  PointArray x(5, 2);
  x << 0.5, 0.5,             //
      0.509, 0.5,            // overlaps robot 0 by 1 mm
      0.3, 0.3,              //
      0.3, 0.31,             // touches robot 2 exactly: not an overlap
      0.002, 0.5;            // 3 mm into the left wall
  OverlapCounter counter(world, 5);
  OverlapStats stats = counter.measure(x);
  EXPECT_EQ(stats.robot_pairs, 1);
  EXPECT_EQ(stats.contacts, 2);
  EXPECT_NEAR(stats.max_overlap_m, 0.003, 1e-12);
  x.row(2) << 0.8, 0.8 - 0.1 - 0.001;  // 4 mm into the obstacle
  EXPECT_EQ(test::countAllocations([&] { stats = counter.measure(x); }), 0u);
  EXPECT_EQ(stats.contacts, 3);
  EXPECT_NEAR(stats.max_overlap_m, 0.004, 1e-12);
  EXPECT_THROW(counter.measure(PointArray(4, 2)), ContractError);
}

ScenarioConfig shortRun(const std::string& plant) {
  ScenarioConfig c;
  c.scenario = "transport";
  c.params<SwarmParams>().robots = 400;
  c.params<TimeParams>().duration_s = 0.6;
  c.params<OutputParams>().quiet = true;
  c.params<ModelParams>().plant = plant;
  return c;
}

// The reference L2 against an independent estimate: the KDE of the positions at the reference
// bandwidth, computed here, whatever bandwidth the run's own estimator uses.
TEST(EvaluationMetrics, ReferenceL2IsTheFixedBandwidthKdeOfThePositions) {
  ScenarioConfig c = shortRun("ideal");
  c.params<DensityKernelParams>().bandwidth_m = 0.09;  // the run's own, different from the reference
  Simulation simulation(c);
  for (int k = 0; k < 10; ++k) simulation.advance();
  EvaluationMetrics metrics(simulation.model(), c.params<EvaluationParams>());
  std::vector<double> values(EvaluationMetrics::columns().size());
  metrics.sample(simulation.state(), engine::ContactStats{}, values.data());
  EXPECT_DOUBLE_EQ(metrics.referenceBandwidth_m(), 0.045);
  const control::Grid& grid = simulation.model().grid;
  control::KernelDensityEstimator kde(grid, 0.045, c.params<SwarmParams>().robots, control::KdeOptions{control::KdeMethod::Truncated, 4});
  GridField p_ref = grid.zeros();
  kde.estimate(simulation.state().positions_m, p_ref);
  const double reference = control::l2Distance(grid, p_ref, simulation.state().p_star);
  EXPECT_NEAR(values[3], reference, 1e-6 * reference);
  EXPECT_GT(std::abs(values[3] - simulation.state().l2_error), 0.01) << "the run's own h must not matter";
  // sw2 > 0, fractions in [0, 1], the region's mass at least the chosen fraction.
  EXPECT_GT(values[0], 0.0);
  EXPECT_GE(values[1], 0.0);
  EXPECT_LE(values[1], 1.0);
  EXPECT_GE(values[2], c.params<EvaluationParams>().region_mass_fraction - 1e-12);
  EXPECT_EQ(metrics.overlaps().contacts, 0) << "point robots never overlap";
}

// At large N the run's estimator bins every robot; the reference estimate is then made from those
// bins (no pass over the robots), and is still the reference KDE of the positions.
TEST(EvaluationMetrics, ReferenceFromTheRunsBinsIsTheReferenceKdeOfThePositions) {
  ScenarioConfig c = shortRun("ideal");
  c.params<SwarmParams>().robots = 20000;
  c.params<DensityKernelParams>().bandwidth_m = 0.03;  // binned: 4 nodes per cell
  c.params<EvaluationParams>().reference_bandwidth_m = 0.09;           // 2 nodes per cell (h / 8 per node): a coarsening of the run's
  Simulation simulation(c);
  for (int k = 0; k < 5; ++k) simulation.advance();
  const control::KernelDensityEstimator* run_kde = simulation.estimator().centralKde();
  ASSERT_NE(run_kde, nullptr);
  ASSERT_EQ(run_kde->lastMethod(), control::KdeMethod::Binned);
  EvaluationMetrics metrics(simulation.model(), c.params<EvaluationParams>(), run_kde);
  EvaluationMetrics own(simulation.model(), c.params<EvaluationParams>());
  std::vector<double> values(EvaluationMetrics::columns().size()), own_values(values.size());
  metrics.sample(simulation.state(), engine::ContactStats{}, values.data());
  own.sample(simulation.state(), engine::ContactStats{}, own_values.data());
  const control::Grid& grid = simulation.model().grid;
  control::KernelDensityEstimator kde(grid, 0.09, c.params<SwarmParams>().robots, control::KdeOptions{control::KdeMethod::Binned, 2});
  GridField p_ref = grid.zeros();
  kde.estimate(simulation.state().positions_m, p_ref);
  const double reference = control::l2Distance(grid, p_ref, simulation.state().p_star);
  EXPECT_NEAR(values[3], reference, 1e-12 * reference);
  EXPECT_NEAR(own_values[3], reference, 1e-12 * reference);
  JsonObject summary, own_summary;
  metrics.writeSummary(summary);
  own.writeSummary(own_summary);
  EXPECT_NE(summary.str().find("\"reference_from_run_bins_samples\": 1"), std::string::npos) << summary.str();
  EXPECT_NE(own_summary.str().find("\"reference_from_run_bins_samples\": 0"), std::string::npos);
  EXPECT_EQ(test::countAllocations([&] { metrics.sample(simulation.state(), engine::ContactStats{}, values.data()); }), 0u);
}

// The metrics only read the state: a run with them is bitwise the run without them.
TEST(EvaluationMetrics, DoNotChangeTheRun) {
  for (const char* plant : {"box2d", "ideal"}) {
    ScenarioConfig c = shortRun(plant);
    Simulation plain(c);
    Simulation measured(c);
    EvaluationMetrics metrics(measured.model(), c.params<EvaluationParams>());
    std::vector<double> values(EvaluationMetrics::columns().size());
    for (int k = 0; k < 30; ++k) {
      plain.advance();
      measured.advance();
      if (k % 5 == 0) metrics.sample(measured.state(), measured.contacts(), values.data());
    }
    EXPECT_EQ(hashArray(plain.state().positions_m), hashArray(measured.state().positions_m)) << plant;
  }
}

// Box2D's contact list is from the step before; by position, every overlap of the reported
// positions is counted, as brute force over those positions finds.
TEST(EvaluationMetrics, ContactsAreThoseOfTheReportedPositions) {
  ScenarioConfig c = shortRun("box2d");
  c.params<SwarmParams>().robots = 1500;
  c.params<DensityKernelParams>().bandwidth_m = 0.045;
  Simulation simulation(c);
  for (int k = 0; k < 20; ++k) simulation.advance();
  EvaluationMetrics metrics(simulation.model(), c.params<EvaluationParams>());
  std::vector<double> values(EvaluationMetrics::columns().size());
  metrics.sample(simulation.state(), simulation.contacts(), values.data());
  const OverlapStats reference = measureOverlapsBruteForce(simulation.model().world, simulation.state().positions_m);
  EXPECT_GT(reference.robot_pairs, 0);
  EXPECT_EQ(metrics.overlaps().contacts, reference.contacts);
  EXPECT_EQ(metrics.overlaps().max_overlap_m, reference.max_overlap_m);
  EXPECT_EQ(values[4], simulation.contacts().touching_pairs);  // Box2D's own figures kept beside them
}

// The histogram metrics against a count by hand: robots binned by floor(x / bin width), p*'s bin
// masses summed from its cells, then the two distances by their definitions.
TEST(EvaluationMetrics, HellingerAndTotalVariationAreThoseOfTheBinCounts) {
  ScenarioConfig c = shortRun("ideal");
  c.params<SwarmParams>().robots = 3000;
  c.params<EvaluationParams>().metric_bins_x = 4;
  c.params<EvaluationParams>().metric_bins_y = 2;
  Simulation simulation(c);
  for (int k = 0; k < 10; ++k) simulation.advance();
  EvaluationMetrics metrics(simulation.model(), c.params<EvaluationParams>());
  std::vector<double> values(EvaluationMetrics::columns().size());
  metrics.sample(simulation.state(), engine::ContactStats{}, values.data());
  const control::Grid& grid = simulation.model().grid;
  const PointArray& x = simulation.state().positions_m;
  const GridField& p_star = simulation.state().p_star;
  double counts[2][4] = {}, masses[2][4] = {}, total_mass = 0.0;
  for (Eigen::Index i = 0; i < x.rows(); ++i) {
    const int bx = std::min(3, static_cast<int>(std::floor(x(i, 0) / (grid.width_m / 4))));
    const int by = std::min(1, static_cast<int>(std::floor(x(i, 1) / (grid.height_m / 2))));
    counts[by][bx] += 1.0 / static_cast<double>(x.rows());
  }
  for (int iy = 0; iy < grid.ny; ++iy)
    for (int ix = 0; ix < grid.nx; ++ix) {
      masses[iy * 2 / grid.ny][ix * 4 / grid.nx] += p_star(iy, ix);
      total_mass += p_star(iy, ix);
    }
  double tv = 0.0, h2 = 0.0;
  for (int by = 0; by < 2; ++by)
    for (int bx = 0; bx < 4; ++bx) {
      const double m = masses[by][bx] / total_mass;
      tv += 0.5 * std::abs(counts[by][bx] - m);
      h2 += 0.5 * std::pow(std::sqrt(counts[by][bx]) - std::sqrt(m), 2);
    }
  EXPECT_NEAR(values[6], std::sqrt(h2), 1e-12);
  EXPECT_NEAR(values[7], tv, 1e-12);
  EXPECT_GT(values[7], 0.01) << "the swarm has not arrived yet: the test needs a nonzero distance";
  EXPECT_LE(values[6] * values[6], values[7] + 1e-15);  // H^2 <= TV <= sqrt(2) H
  EXPECT_LE(values[7], std::sqrt(2.0) * values[6] + 1e-15);
  EXPECT_EQ(test::countAllocations([&] { metrics.sample(simulation.state(), engine::ContactStats{}, values.data()); }), 0u);
}

// The settling time is the first sample from which the chosen metric stays at or below epsilon,
// read here from the samples themselves; an epsilon never met gives none.
TEST(EvaluationMetrics, SettlingTimeIsWhenTheMetricLastEnteredTheBand) {
  ScenarioConfig c = shortRun("ideal");
  c.params<TimeParams>().duration_s = 12.0;
  c.params<EvaluationParams>().settling_metric = SettlingMetric::TotalVariation;
  Simulation simulation(c);
  std::vector<std::pair<double, double>> series;  // (t, total variation)
  EvaluationMetrics metrics(simulation.model(), c.params<EvaluationParams>());
  std::vector<double> values(EvaluationMetrics::columns().size());
  for (int k = 0; k < 1200; ++k) {
    if (k % 10 == 0) {
      metrics.sample(simulation.state(), engine::ContactStats{}, values.data());
      series.emplace_back(simulation.state().time_s, values[7]);
    }
    simulation.advance();
  }
  ASSERT_GT(series.front().second, 0.3) << "the swarm must start far from p*";
  const auto settled = [&](double epsilon) {
    std::optional<double> since;
    for (const auto& [t, tv] : series)
      if (tv > epsilon)
        since.reset();
      else if (!since)
        since = t;
    return since;
  };
  ASSERT_TRUE(settled(0.2).has_value()) << "the default epsilon is met in 12 s";
  EXPECT_GT(*settled(0.2), 1.0);
  ASSERT_TRUE(metrics.settlingTime_s().has_value());
  EXPECT_DOUBLE_EQ(*metrics.settlingTime_s(), *settled(0.2));
  // Another epsilon, between the first and the last value, through a second run of the same samples.
  const double epsilon = 0.5 * (series.front().second + series.back().second);
  c.params<EvaluationParams>().settling_epsilon = epsilon;
  Simulation again(c);
  EvaluationMetrics replayed(again.model(), c.params<EvaluationParams>());
  for (int k = 0; k < 1200; ++k) {
    if (k % 10 == 0) replayed.sample(again.state(), engine::ContactStats{}, values.data());
    again.advance();
  }
  ASSERT_TRUE(replayed.settlingTime_s().has_value());
  EXPECT_DOUBLE_EQ(*replayed.settlingTime_s(), *settled(epsilon));
  EXPECT_LT(*replayed.settlingTime_s(), *settled(0.2));
  c.params<EvaluationParams>().settling_epsilon = 1e-6;  // below the 1/sqrt(N) floor: never met
  EvaluationMetrics never(simulation.model(), c.params<EvaluationParams>());
  never.sample(simulation.state(), engine::ContactStats{}, values.data());
  EXPECT_FALSE(never.settlingTime_s().has_value());
}

// Bins that do not divide the grid are refused before the run, naming the key and the grid.
TEST(EvaluationMetrics, BinsThatDoNotDivideTheGridAreRefused) {
  ScenarioConfig c = shortRun("ideal");
  try {
    setParameter(c, "metric-bins", "7x8", "test");
    Simulation simulation(c);
    FAIL() << "7 does not divide 64";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("metric-bins"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("64x64"), std::string::npos) << e.what();
  }
  setParameter(c, "metric-bins", "16", "test");
  EXPECT_EQ(c.params<EvaluationParams>().metric_bins_x, 16);
  EXPECT_EQ(c.params<EvaluationParams>().metric_bins_y, 16);
}

}  // namespace
}  // namespace swarm::scenario

// estimators consensus and local-kde, controller feedback-local (scenarios/parts/): each robot's own
// estimate against the central KDE, the bad inputs of the communication model, and the pairing of
// laws and estimators.
#include <swarm/common/format.hpp>
#include <swarm/common/parallel.hpp>
#include <swarm/common/rng.hpp>
#include <swarm/control/cosine_basis.hpp>
#include "../sections.hpp"

#include <swarm/scenario/factory.hpp>
#include <swarm/scenario/registry.hpp>
#include <swarm/scenario/simulation.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "../../common/thread_count_guard.hpp"

namespace swarm::scenario {
namespace {

ScenarioConfig distributed(const std::string& estimator, int robots, double comm_radius_m) {
  ScenarioConfig c;
  c.params<SwarmParams>().robots = robots;
  c.params<OutputParams>().quiet = true;
  c.params<ModelParams>().plant = "ideal";
  c.params<ModelParams>().estimator = estimator;
  c.params<ModelParams>().controller = "feedback-local";
  setParameter(c, "comm-radius", formatNumber(comm_radius_m), "test");
  return c;
}

// ||p_i - q|| / ||q|| for robot i's normalised estimate against coefficients q (mass 1), by Parseval.
double relativeDistance(const LocalEstimates& local, int i, const std::vector<double>& q) {
  const control::CosineBasis& b = *local.basis;
  std::vector<double> zero(q.size(), 0.0);
  return std::sqrt(b.normalisedL2DistanceSquared(local.coefficients.row(i).data(), q.data()) /
                   b.l2DistanceSquared(q.data(), zero.data()));
}

// The central estimate in the basis: the mean kernel of the robots.
std::vector<double> centralCoefficients(const control::CosineBasis& basis, const PointArray& x) {
  std::vector<double> c(static_cast<std::size_t>(basis.size()), 0.0);
  for (Eigen::Index i = 0; i < x.rows(); ++i) basis.addKernelCoefficients(x(i, 0), x(i, 1), 1.0 / x.rows(), c.data());
  return c;
}

// The correctness test: on a complete graph with enough rounds every robot's estimate is the
// central KDE. In the basis, to 1e-6 relative (Metropolis weights make one round the exact mean);
// and, with a basis fine enough (modes down to 1e-8), also against the grid KDE itself.
TEST(ConsensusEstimator, OnACompleteGraphEveryRobotHasTheCentralKde) {
  ScenarioConfig c = distributed("consensus", 120, std::sqrt(2.0));  // the diagonal: everyone hears everyone
  setParameter(c, "comm-rounds", "3", "test");
  setParameter(c, "consensus-modes", "1e-8", "test");
  Simulation simulation(c);
  for (int period = 0; period < 5; ++period) simulation.advance();  // moving robots: tracking, then rounds
  const SimulationState& s = simulation.state();
  const LocalEstimates& local = s.local_estimates;
  ASSERT_FALSE(local.empty());
  const std::vector<double> central = centralCoefficients(*local.basis, s.positions_m);
  GridField on_grid;
  for (int i = 0; i < c.params<SwarmParams>().robots; ++i) {
    EXPECT_LT(relativeDistance(local, i, central), 1e-6) << "robot " << i;
    if (i % 30 == 0) {
      local.basis->evaluateOnGrid(local.coefficients.row(i).data(), simulation.model().grid, on_grid);
      on_grid /= local.basis->mass(local.coefficients.row(i).data());
      EXPECT_LT((on_grid - s.p_hat).norm() / s.p_hat.norm(), 1e-6) << "robot " << i << " against the grid KDE";
    }
  }
  // local-kde on a complete graph is the central KDE at once.
  ScenarioConfig naive = c;
  naive.params<ModelParams>().estimator = "local-kde";
  Simulation baseline(naive);
  const LocalEstimates& l = baseline.state().local_estimates;
  const std::vector<double> start = centralCoefficients(*l.basis, baseline.state().positions_m);
  for (int i = 0; i < c.params<SwarmParams>().robots; i += 7) EXPECT_LT(relativeDistance(l, i, start), 1e-12) << i;
}

// On a sparse graph one round a period leaves a disagreement that more rounds reduce.
TEST(ConsensusEstimator, MoreRoundsAgreeBetter) {
  double previous = INFINITY;
  for (const char* rounds : {"1", "4", "16"}) {
    ScenarioConfig c = distributed("consensus", 400, 0.15);
    setParameter(c, "comm-rounds", rounds, "test");
    c.params<ModelParams>().controller = "none";
    c.params<ModelParams>().estimator = "consensus";
    c.params<ModelParams>().controller = "feedback-local";
    Simulation simulation(c);
    for (int period = 0; period < 10; ++period) simulation.advance();
    const SimulationState& s = simulation.state();
    const std::vector<double> central = centralCoefficients(*s.local_estimates.basis, s.positions_m);
    double mean = 0;
    for (int i = 0; i < c.params<SwarmParams>().robots; ++i) mean += relativeDistance(s.local_estimates, i, central) / c.params<SwarmParams>().robots;
    std::printf("rounds %s: mean relative disagreement %.4f\n", rounds, mean);
    EXPECT_LT(mean, 0.8 * previous) << rounds;
    previous = mean;
  }
}

TEST(ConsensusEstimator, SameRunForOneAndThreeThreads) {
  ScenarioConfig c = distributed("consensus", 1500, 0.08);  // several chunks in every distributed stage
  setParameter(c, "comm-loss", "0.2", "test");
  setParameter(c, "comm-rounds", "2", "test");
  test::ThreadCountGuard threads;
  threads.set(1);
  Simulation one(c);
  for (int k = 0; k < 5; ++k) one.advance();
  threads.set(3);
  Simulation three(c);
  for (int k = 0; k < 5; ++k) three.advance();
  EXPECT_TRUE(one.state().positions_m == three.state().positions_m);
  EXPECT_TRUE(one.state().local_estimates.coefficients == three.state().local_estimates.coefficients);
}

std::string errorOf(ScenarioConfig c) {
  try {
    Simulation simulation(c);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(ConsensusEstimator, BadInputNamesTheKeyAndTheRange) {
  ScenarioConfig c;
  EXPECT_NE(errorOf(distributed("consensus", 100, 2.0)).find("comm-radius"), std::string::npos);
  EXPECT_NE(errorOf(distributed("consensus", 100, 2.0)).find("1.414"), std::string::npos);
  EXPECT_THROW(setParameter(c, "comm-radius", "0", "--set"), InputError);
  EXPECT_THROW(setParameter(c, "comm-loss", "1", "--set"), InputError);
  EXPECT_THROW(setParameter(c, "comm-loss", "-0.1", "--set"), InputError);
  EXPECT_THROW(setParameter(c, "comm-rounds", "0", "--set"), InputError);
  ScenarioConfig unstable = distributed("consensus", 400, 0.2);
  setParameter(unstable, "consensus-step", "0.5", "test");  // degree ~50 needs a step below 0.02
  const std::string message = errorOf(unstable);
  EXPECT_NE(message.find("consensus-step = 0.5 is unstable"), std::string::npos) << message;
  EXPECT_NE(message.find("must be below 1 / "), std::string::npos) << message;
}

TEST(ConsensusEstimator, ASplitGraphIsAWarning) {
  Simulation split(distributed("consensus", 200, 0.02));
  bool warned = false;
  for (const auto& w : split.warnings()) warned = warned || w.find("components") != std::string::npos;
  EXPECT_TRUE(warned);
}

TEST(LocalFeedback, LawsAndEstimatorsArePaired) {
  ScenarioConfig central_law = distributed("consensus", 100, 0.2);
  central_law.params<ModelParams>().controller = "feedback";
  EXPECT_NE(errorOf(central_law).find("feedback-local"), std::string::npos) << errorOf(central_law);
  ScenarioConfig no_local = distributed("kde", 100, 0.2);
  EXPECT_NE(errorOf(no_local).find("does not make"), std::string::npos) << errorOf(no_local);
  ScenarioConfig open_loop = distributed("consensus", 100, 0.2);
  open_loop.params<ModelParams>().controller = "none";  // reads no estimate: the open-loop baseline
  EXPECT_EQ(errorOf(open_loop), "");
}

// A hand-made estimate: every robot believes p = (1 + a cos(pi x / W)) / (W H) and the target is
// uniform, so v = -(alpha - sigma) p'(x) / p(x) along x and 0 along y, exactly.
TEST(LocalFeedback, TheLawAtEachRobotFromItsOwnSeries) {
  ScenarioConfig c = distributed("consensus", 6, 0.2);
  setParameter(c, "target", "uniform", "test");
  c.params<TargetParams>().smoothing_m = 0.0;
  c.params<ModelParams>().max_speed_m_per_s = std::numeric_limits<double>::infinity();
  Simulation simulation(c);
  const SimulationModel& m = simulation.model();
  const control::CosineBasis& basis = *simulation.state().local_estimates.basis;
  int cosine_x = -1;
  for (int k = 0; k < basis.size(); ++k)
    if (basis.k(k) == 1 && basis.l(k) == 0) cosine_x = k;
  ASSERT_GE(cosine_x, 0);
  const double a = 0.4, alpha = c.params<PaperLawParams>().alpha_m2_per_s, sigma = c.params<ModelParams>().sigma_m2_per_s;
  control::CoefficientMatrix own = control::CoefficientMatrix::Zero(c.params<SwarmParams>().robots, simulation.state().local_estimates.coefficients.cols());
  for (int i = 0; i < c.params<SwarmParams>().robots; ++i) {
    own(i, 0) = 1.0;
    own(i, cosine_x) = a;
  }
  LocalEstimates local{&basis, own};
  std::vector<std::string> warnings;
  auto controller = buildController(c, "feedback-local", m, nullptr, warnings).controller;
  PointArray v = PointArray::Zero(c.params<SwarmParams>().robots, 2);
  GridField vx = m.grid.zeros(), vy = m.grid.zeros();
  ControlOutput out{v, vx, vy, std::nullopt};
  const ControlInput in{m.grid, simulation.state(), simulation.state().p_hat, local, simulation.state().p_star, 0.0, sigma,
                        std::numeric_limits<double>::infinity(), nullptr, nullptr, m.robots};
  struct : StageTimer {
    void finished(Stage) override {}
    void elapsed(Stage) override {}
  } timer;
  controller->compute(in, out, timer);
  for (int i = 0; i < c.params<SwarmParams>().robots; ++i) {
    const double x = simulation.state().positions_m(i, 0), w = c.params<ArenaParams>().width_m;
    const double p = 1.0 + a * std::cos(std::numbers::pi * x / w);
    const double dp = -a * std::numbers::pi / w * std::sin(std::numbers::pi * x / w);
    EXPECT_NEAR(v(i, 0), -(alpha - sigma) * dp / p, 1e-9) << i;  // p* uniform: its gradient is 0 on the grid
    EXPECT_NEAR(v(i, 1), 0.0, 1e-12) << i;
  }
}

// The paper's transport with every robot on its own estimate still converges (more slowly).
TEST(LocalFeedback, ConvergenceOfTheTransportOnConsensus) {
  ScenarioConfig c = distributed("consensus", 500, 0.15);
  c.params<ModelParams>().plant = "ideal";
  setParameter(c, "comm-rounds", "3", "test");
  c.params<TimeParams>().duration_s = 6.0;
  Simulation simulation(c);
  ASSERT_EQ(simulation.state().p_hat.rows(), 64);
  const double initial = simulation.state().l2_error;
  for (int k = 0; k < 300; ++k) simulation.advance();
  std::printf("consensus transport: l2 %.3f -> %.3f\n", initial, simulation.state().l2_error);
  EXPECT_LT(simulation.state().l2_error, 0.45 * initial);  // open loop stays at ~1.0x
}

}  // namespace
}  // namespace swarm::scenario

// controllers markov and psg-imc (scenarios/parts/markov_controllers.cpp) on robots, each against its
// paper's claim: the homogeneous chain's histogram approaches p* at the rate of the chain's
// second-largest eigenvalue modulus until the 1/sqrt(N) floor (Açıkmeşe & Bayard 2012), and the
// Hellinger-feedback chain reaches the same error with far fewer bin transitions (Bandyopadhyay,
// Chung & Hadaegh 2017). Then bitwise runs for any thread count, and the named refusals.
#include "part_test_support.hpp"

#include <swarm/common/hash.hpp>
#include <swarm/control/bins.hpp>
#include <swarm/control/markov_chain.hpp>
#include <swarm/scenario/outputs.hpp>
#include "../sections.hpp"

#include <gtest/gtest.h>

#include "../../common/input_error_text.hpp"
#include "../../common/thread_count_guard.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>

namespace swarm::scenario {
namespace {

// Ideal robots without noise and without a speed limit, the chain stepping every period and the
// approach closing in one: each period the swarm's histogram is one step of the chain exactly.
ScenarioConfig chainEveryPeriod(const std::string& law, int robots) {
  ScenarioConfig c;
  setParameters(c, {{"controller", law},
                    {"plant", "ideal"},
                    {"robots", std::to_string(robots)},
                    {"sigma", "0"},
                    {"max-speed", "inf"},
                    {"markov-bins", "4"},
                    {"markov-period", "0.02"},
                    {"approach-time", "0.02"},
                    {"initial", "corner"},
                    {"duration", "10"},
                    {"quiet", "true"}});
  return c;
}

// The SLEM from the dense matrix by Eigen's general (non-symmetric) eigensolver: independent of the
// chain's own symmetric computation.
double slemOfTheDenseMatrix(const control::BinMarkovChain& chain) {
  const Eigen::VectorXcd eigenvalues = Eigen::EigenSolver<Eigen::MatrixXd>(chain.dense()).eigenvalues();
  std::vector<double> moduli;
  for (Eigen::Index k = 0; k < eigenvalues.size(); ++k) moduli.push_back(std::abs(eigenvalues[k]));
  std::sort(moduli.rbegin(), moduli.rend());
  return moduli[1];
}

// ||(h - theta) / sqrt(theta)||: the chain's contraction norm (docs/baselines.md).
double chiNorm(const Eigen::VectorXd& h, const Eigen::VectorXd& theta) {
  return ((h - theta).array() / theta.array().sqrt()).matrix().norm();
}

TEST(MarkovController, HistogramApproachesTheTargetAtTheSlemRateUntilTheFloor) {
  const int n = 100000;
  Simulation simulation(chainEveryPeriod("markov", n));
  const control::BinGrid bins(simulation.model().grid, 4, 4);
  Eigen::VectorXd theta, h;
  control::binMasses(bins, simulation.model().p_star, theta);
  const control::BinMarkovChain chain(bins, theta);
  const double slem = slemOfTheDenseMatrix(chain);
  // The floor: E ||y||^2 = (K - 1) / N for a multinomial histogram of theta.
  const double floor = std::sqrt((bins.binCount() - 1.0) / n);
  std::vector<double> norms;
  for (int k = 0; k <= 320; ++k) {
    control::binHistogram(bins, simulation.state().positions_m, h);
    norms.push_back(chiNorm(h, theta));
    simulation.advance();
  }
  // Fit log ||y_k|| = a + k log r from the step where it fell tenfold to the last one 8 floors up
  // (the faster modes gone, the noise not yet there).
  std::size_t first = 0, last = 0;
  while (first < norms.size() && norms[first] > 0.1 * norms[0]) ++first;
  for (std::size_t k = first; k < norms.size() && norms[k] > 8.0 * floor; ++k) last = k;
  ASSERT_GE(last, first + 6) << "too few steps in the fit window: SLEM " << slem;
  double sk = 0, sl = 0, skk = 0, skl = 0;
  const double count = static_cast<double>(last - first + 1);
  for (std::size_t k = first; k <= last; ++k) {
    const double l = std::log(norms[k]);
    sk += k, sl += l, skk += static_cast<double>(k) * k, skl += k * l;
  }
  const double log_rate = (count * skl - sk * sl) / (count * skk - sk * sk);
  RecordProperty("slem", std::to_string(slem));
  RecordProperty("fitted_rate", std::to_string(std::exp(log_rate)));
  RecordProperty("fit_steps", std::to_string(first) + "-" + std::to_string(last));
  EXPECT_NEAR(log_rate / std::log(slem), 1.0, 0.15) << "fitted rate " << std::exp(log_rate) << " against SLEM " << slem;
  // The part reports the same SLEM, and at the end the swarm sits at the floor (within 3x).
  EXPECT_NEAR(*findJsonNumber(test::partSummaries(simulation), "slem"), slem, 1e-9);
  double tail = 0.0;
  for (std::size_t k = norms.size() - 20; k < norms.size(); ++k) tail += norms[k] * norms[k] / 20.0;
  EXPECT_LT(std::sqrt(tail), 3.0 * floor);
}

// Mean Hellinger distance of the last `window` periods and the transitions per robot and second of
// the run's second half, for one law on the same swarm.
struct Equilibrium {
  double hellinger = 0.0;
  double transitions_per_robot_s = 0.0;
};

Equilibrium runToEquilibrium(const std::string& law) {
  ScenarioConfig c;
  setParameters(c, {{"controller", law},
                    {"plant", "ideal"},
                    {"robots", "4000"},
                    {"dt", "0.05"},
                    {"duration", "80"},
                    {"markov-period", "0.5"},
                    {"approach-time", "0.1"},
                    {"quiet", "true"}});
  Simulation simulation(c);
  Equilibrium result;
  int samples = 0;
  const std::int64_t periods = simulation.model().controlPeriods();
  for (std::int64_t k = 0; k < periods; ++k) {
    simulation.advance();
    if (k >= periods / 2 && k % 10 == 0) {
      result.hellinger += test::binHellinger(simulation, simulation.state().positions_m, 8);
      ++samples;
    }
  }
  result.hellinger /= samples;
  result.transitions_per_robot_s =
      *findJsonNumber(test::partSummaries(simulation), "transitions_per_robot_s_second_half");
  return result;
}

TEST(PsgImcController, ReachesTheHomogeneousChainsErrorWithFarFewerTransitions) {
  const Equilibrium markov = runToEquilibrium("markov");
  const Equilibrium psg = runToEquilibrium("psg-imc");
  RecordProperty("hellinger_markov", std::to_string(markov.hellinger));
  RecordProperty("hellinger_psg_imc", std::to_string(psg.hellinger));
  RecordProperty("transitions_markov", std::to_string(markov.transitions_per_robot_s));
  RecordProperty("transitions_psg_imc", std::to_string(psg.transitions_per_robot_s));
  const double floor = std::sqrt(63.0 / (8.0 * 4000));
  EXPECT_LT(markov.hellinger, 1.6 * floor) << "the homogeneous chain reaches the floor";
  EXPECT_LT(psg.hellinger, 1.25 * markov.hellinger) << "matching final error";
  EXPECT_LT(psg.transitions_per_robot_s, 0.35 * markov.transitions_per_robot_s) << "far fewer transitions";
}

TEST(MarkovController, RunsAreBitwiseTheSameForAnyThreadCount) {
  for (const char* law : {"markov", "psg-imc"}) {
    std::vector<std::uint64_t> hashes;
    for (const int threads : {1, 2, 5}) {
      swarm::test::ThreadCountGuard guard;
      guard.set(threads);
      ScenarioConfig c = chainEveryPeriod(law, 9000);
      setParameters(c, {{"sigma", "0.0005"}, {"max-speed", "0.5"}, {"markov-period", "0.2"}, {"approach-time", "0.2"}});
      Simulation simulation(c);
      for (int k = 0; k < 60; ++k) simulation.advance();
      hashes.push_back(hashArray(simulation.state().positions_m));
    }
    EXPECT_EQ(hashes[0], hashes[1]) << law;
    EXPECT_EQ(hashes[0], hashes[2]) << law;
  }
}

TEST(MarkovController, PsgImcReadsEachRobotsOwnEstimateWithADistributedEstimator) {
  ScenarioConfig c = chainEveryPeriod("psg-imc", 300);
  setParameters(c, {{"estimator", "consensus"}, {"markov-period", "0.2"}, {"approach-time", "0.2"}});
  Simulation simulation(c);
  for (int k = 0; k < 30; ++k) simulation.advance();
  const double feedback = test::partMetric(simulation, "psg_feedback");
  EXPECT_GT(feedback, 0.0);
  EXPECT_LE(feedback, 1.0);
}

TEST(MarkovController, RefusesBadParametersByName) {
  ScenarioConfig c = chainEveryPeriod("markov", 100);
  setParameters(c, {{"markov-bins", "5x4"}});
  std::string error = swarm::test::inputErrorText([&] { Simulation simulation(c); });
  EXPECT_NE(error.find("markov-bins = 5x4"), std::string::npos) << error;
  EXPECT_NE(error.find("must divide the grid"), std::string::npos) << error;
  c = chainEveryPeriod("markov", 100);
  setParameters(c, {{"markov-period", "0.01"}});
  error = swarm::test::inputErrorText([&] { Simulation simulation(c); });
  EXPECT_NE(error.find("markov-period = 0.01 s: below the control period"), std::string::npos) << error;
  c = chainEveryPeriod("psg-imc", 100);
  setParameters(c, {{"approach-time", "0.001"}});
  error = swarm::test::inputErrorText([&] { Simulation simulation(c); });
  EXPECT_NE(error.find("approach-time = 0.001 s"), std::string::npos) << error;
  EXPECT_NE(swarm::test::inputErrorText([&] { setParameter(c, "markov-laziness", "1", "test"); }).find("markov-laziness"),
            std::string::npos);
}

}  // namespace
}  // namespace swarm::scenario

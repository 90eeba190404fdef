// control/comm_graph: the neighbour graph against brute force, and consensus against linear
// algebra: the average on a complete graph, and the rate set by the Laplacian's lambda_2.
#include <swarm/common/parallel.hpp>
#include <swarm/common/rng.hpp>
#include <swarm/control/comm_graph.hpp>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <vector>

#include "../common/thread_count_guard.hpp"

namespace swarm::control {
namespace {

PointArray randomPoints(int n, std::uint64_t seed, double side = 1.0) {
  Rng rng(seed);
  PointArray x(n, 2);
  for (int i = 0; i < n; ++i) x.row(i) << rng.uniform(0, side), rng.uniform(0, side);
  return x;
}

// Components by depth-first search over the brute-force adjacency.
int bruteForceComponents(const std::vector<std::vector<int>>& adjacency) {
  std::vector<int> seen(adjacency.size(), 0);
  int components = 0;
  for (std::size_t s = 0; s < adjacency.size(); ++s) {
    if (seen[s]) continue;
    ++components;
    std::vector<int> stack{static_cast<int>(s)};
    seen[s] = 1;
    while (!stack.empty()) {
      const int i = stack.back();
      stack.pop_back();
      for (int j : adjacency[static_cast<std::size_t>(i)])
        if (!seen[static_cast<std::size_t>(j)]) seen[static_cast<std::size_t>(j)] = 1, stack.push_back(j);
    }
  }
  return components;
}

TEST(CommGraph, MatchesBruteForceNeighboursDegreesAndComponents) {
  for (const double radius : {0.02, 0.05, 0.12}) {
    const int n = 1500;
    const PointArray x = randomPoints(n, 11);
    CommGraph graph(1.0, 1.0, radius, n, 64);
    graph.build(x);
    std::vector<std::vector<int>> adjacency(n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        if (i != j && (x.row(i) - x.row(j)).norm() < radius) adjacency[static_cast<std::size_t>(i)].push_back(j);
    int dmin = n, dmax = 0;
    double dsum = 0;
    for (int i = 0; i < n; ++i) {
      std::vector<int> got(graph.neighboursOf(i), graph.neighboursOf(i) + graph.degree(i));
      std::sort(got.begin(), got.end());
      ASSERT_EQ(got, adjacency[static_cast<std::size_t>(i)]) << "robot " << i << " at radius " << radius;
      const int d = static_cast<int>(adjacency[static_cast<std::size_t>(i)].size());
      dmin = std::min(dmin, d), dmax = std::max(dmax, d), dsum += d;
    }
    EXPECT_EQ(graph.stats().degree_min, dmin);
    EXPECT_EQ(graph.stats().degree_max, dmax);
    EXPECT_DOUBLE_EQ(graph.stats().degree_mean, dsum / n);
    EXPECT_EQ(graph.stats().components, bruteForceComponents(adjacency)) << radius;
  }
}

TEST(CommGraph, AsksWhetherALinkIsBlockedOncePerPairLowerIndexFirst) {
  const int n = 600;
  const PointArray x = randomPoints(n, 12);
  CommGraph graph(1.0, 1.0, 0.08, n, 64);
  std::vector<std::pair<int, int>> asked;
  const std::function<bool(int, int)> count = [&](int i, int j) {
    asked.push_back({i, j});
    return false;
  };
  test::ThreadCountGuard threads;
  threads.set(1);  // the callback appends to one vector
  graph.build(x, &count);
  std::set<std::pair<int, int>> unique(asked.begin(), asked.end());
  EXPECT_EQ(unique.size(), asked.size());
  EXPECT_EQ(static_cast<std::int64_t>(asked.size()), graph.stats().links);
  for (const auto& [i, j] : asked) EXPECT_LT(i, j);
}

TEST(CommGraph, BlockedLinksAreRemovedBothWays) {
  PointArray x(3, 2);
  x << 0.1, 0.5, 0.2, 0.5, 0.3, 0.5;
  CommGraph graph(1.0, 1.0, 0.15, 3, 4);
  const std::function<bool(int, int)> wall = [](int i, int j) { return i == 1 && j == 2; };  // a wall between 1 and 2
  graph.build(x, &wall);
  EXPECT_EQ(graph.degree(0), 1);
  EXPECT_EQ(graph.degree(1), 1);
  EXPECT_EQ(graph.degree(2), 0);
  EXPECT_EQ(graph.stats().components, 2);
}

// On a complete graph, Metropolis weights 1/N make one round the exact average.
TEST(Consensus, OneRoundOnACompleteGraphIsTheAverage) {
  const int n = 40, m = 7;
  const PointArray x = randomPoints(n, 3, 0.2);
  CommGraph graph(1.0, 1.0, 1.0, n, n);
  graph.build(x);
  ASSERT_EQ(graph.stats().degree_min, n - 1);
  CoefficientMatrix a = CoefficientMatrix::Random(n, m), next = a;
  ConsensusScratch scratch;
  consensusRound(graph, ConsensusOptions{}, 0, next, scratch);
  const Eigen::RowVectorXd mean = a.colwise().mean();
  for (int i = 0; i < n; ++i) EXPECT_LT((next.row(i) - mean).cwiseAbs().maxCoeff(), 1e-14);
}

// x <- (I - step L) x: the disagreement (x minus its mean) decays per round by
// max(|1 - step lambda_2|, |1 - step lambda_N|), lambda from the graph Laplacian.
TEST(Consensus, DisagreementDecaysAtTheRateTheLaplaciansSpectrumPredicts) {
  const int n = 150, m = 3;
  PointArray x = randomPoints(n, 21);
  CommGraph graph(1.0, 1.0, 0.2, n, n);
  graph.build(x);
  ASSERT_EQ(graph.stats().components, 1) << "the test needs a connected graph";
  Eigen::MatrixXd laplacian = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < graph.degree(i); ++k) {
      laplacian(i, graph.neighboursOf(i)[k]) -= 1.0;
      laplacian(i, i) += 1.0;
    }
  const Eigen::VectorXd lambda = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(laplacian).eigenvalues();
  ASSERT_NEAR(lambda(0), 0.0, 1e-9);
  ConsensusOptions options;
  options.weights = ConsensusWeights::Uniform;
  options.step = 0.5 / graph.stats().degree_max;
  const double predicted = std::max(std::abs(1 - options.step * lambda(1)), std::abs(1 - options.step * lambda(n - 1)));
  CoefficientMatrix a(n, m);
  Rng rng(17);
  for (int i = 0; i < n; ++i)
    for (int c = 0; c < m; ++c) a(i, c) = rng.uniform(-1, 1);
  const Eigen::RowVectorXd mean = a.colwise().mean();
  const auto disagreement = [&](const CoefficientMatrix& c) { return (c.rowwise() - mean).norm(); };
  // Late rounds, once the faster modes have died out against lambda_2's (lambda_3 is close here).
  std::vector<double> d;
  ConsensusScratch scratch;
  for (int round = 0; round < 2000; ++round) {
    consensusRound(graph, options, static_cast<std::uint64_t>(round), a, scratch);
    d.push_back(disagreement(a));
  }
  // (Rounds 1000-2000: by then lambda_3's share is e^-240 smaller; much later, rounding of the
  // kept mean, ~1e-12, would dominate.)
  const double measured = std::pow(d[1999] / d[999], 1.0 / 1000.0);
  std::printf("lambda_2 = %.4f, predicted rate %.5f per round, measured %.5f\n", lambda(1), predicted, measured);
  // The decay per round, 1 - rate, within 1%.
  EXPECT_NEAR((1 - measured) / (1 - predicted), 1.0, 0.01);
  EXPECT_LT((a.colwise().mean() - mean).cwiseAbs().maxCoeff(), 1e-12) << "the average is kept";
}

// Lost links: the sum over robots is kept (a link fails both ways), and which links fail does not
// depend on the thread that computes them.
TEST(Consensus, LossesKeepTheSumAndDoNotDependOnThreads) {
  const int n = 2000, m = 16;
  const PointArray x = randomPoints(n, 5);
  CommGraph graph(1.0, 1.0, 0.05, n, 64);
  graph.build(x);
  ConsensusOptions options;
  options.loss = 0.3;
  options.seed = 99;
  const CoefficientMatrix a = CoefficientMatrix::Random(n, m);
  CoefficientMatrix one = a, three = a;
  ConsensusScratch scratch;
  test::ThreadCountGuard threads;
  threads.set(1);
  const std::int64_t delivered = consensusRound(graph, options, 7, one, scratch);
  threads.set(3);
  consensusRound(graph, options, 7, three, scratch);
  EXPECT_TRUE(one == three);
  EXPECT_LT((one.colwise().sum() - a.colwise().sum()).cwiseAbs().maxCoeff(), 1e-10);
  const double all = 2.0 * static_cast<double>(graph.stats().links);
  EXPECT_NEAR(static_cast<double>(delivered) / all, 0.7, 0.02);
  for (int i = 0; i < 50; ++i)
    for (int j = i + 1; j < 50; ++j) EXPECT_EQ(linkLost(options, 3, i, j), linkLost(options, 3, j, i));
}

TEST(Consensus, NeighbourhoodMeanIsTheMeanOfTheCountedRobotsHeard) {
  const int n = 300, m = 4;
  const PointArray x = randomPoints(n, 8);
  CommGraph graph(1.0, 1.0, 0.1, n, 64);
  graph.build(x);
  const CoefficientMatrix own = CoefficientMatrix::Random(n, m);
  std::vector<unsigned char> counted(n, 1);
  for (int i = 0; i < n; i += 3) counted[static_cast<std::size_t>(i)] = 0;
  CoefficientMatrix out(n, m);
  neighbourhoodMean(graph, ConsensusOptions{}, 0, own, &counted, out);
  for (int i = 0; i < n; ++i) {
    Eigen::RowVectorXd sum = Eigen::RowVectorXd::Zero(m);
    int heard = 0;
    for (int j = 0; j < n; ++j)
      if (counted[static_cast<std::size_t>(j)] && (j == i || (x.row(i) - x.row(j)).norm() < 0.1)) sum += own.row(j), ++heard;
    const Eigen::RowVectorXd expected = heard > 0 ? Eigen::RowVectorXd(sum / heard) : Eigen::RowVectorXd(own.row(i));
    EXPECT_LT((out.row(i) - expected).cwiseAbs().maxCoeff(), 1e-14) << i;
  }
}

}  // namespace
}  // namespace swarm::control

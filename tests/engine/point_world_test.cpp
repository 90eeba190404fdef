#include <swarm/engine/world.hpp>

#include <swarm/common/parallel.hpp>

#include <gtest/gtest.h>

#include <cstdio>

#include "../common/thread_count_guard.hpp"

namespace swarm::engine {
namespace {

TEST(PointWorld, DiffusesWithSigma) {
  const int n = 4000;
  const double sigma = 1e-4, dt = 0.02;
  const PointArray start = PointArray::Constant(n, 2, 0.5);  // 0.5 m from the walls: ~17 RMS steps
  PointWorld world({1.0, 1.0}, start, sigma, 7);
  const PointArray still = PointArray::Zero(n, 2);
  for (int k = 0; k < 200; ++k) world.step(still, dt);
  const double ratio = (world.positions() - start).rowwise().squaredNorm().mean() / (4 * sigma * 200 * dt);
  std::printf("PointWorld MSD/(4 sigma t) = %.4f\n", ratio);
  EXPECT_NEAR(ratio, 1.0, 0.1);
}

TEST(PointWorld, DriftsWithTheCommandedVelocityAndReportsIt) {
  PointArray start(1, 2);
  start << 0.2, 0.3;
  PointWorld world({1.0, 1.0}, start, 0.0, 1);
  PointArray v(1, 2);
  v << 0.5, -0.25;
  world.step(v, 0.2);
  EXPECT_NEAR(world.positions()(0, 0), 0.3, 1e-15);
  EXPECT_NEAR(world.positions()(0, 1), 0.25, 1e-15);
  EXPECT_EQ(world.velocities(), v);
}

TEST(PointWorld, WallsReflectEvenJumpsLargerThanTheArena) {
  PointArray start(4, 2);
  start << 0.2, 0.5, 0.2, 0.5, 0.8, 0.5, 0.5, 0.1;
  PointWorld world({1.0, 2.0}, start, 0.0, 1);
  PointArray v(4, 2);
  v << 1.0, 0.0,   // 0.2 + 1.0 = 1.2 -> 0.8
      2.5, 0.0,    // 2.7: two walls -> 0.7
      -3.9, 0.0,   // -3.1 -> 0.9
      0.0, -4.3;   // y = -4.2 in a 2 m tall arena: period 4 -> -0.2 -> 0.2
  world.step(v, 1.0);
  EXPECT_NEAR(world.positions()(0, 0), 0.8, 1e-12);
  EXPECT_NEAR(world.positions()(1, 0), 0.7, 1e-12);
  EXPECT_NEAR(world.positions()(2, 0), 0.9, 1e-12);
  EXPECT_NEAR(world.positions()(3, 1), 0.2, 1e-12);
}

TEST(PointWorld, StrongNoiseStaysInsideAndSpreadsUniformly) {
  const int n = 2000;
  PointWorld world({2.0, 1.0}, PointArray::Constant(n, 2, 0.5), 0.5, 3);  // ~0.14 m per step
  const PointArray still = PointArray::Zero(n, 2);
  for (int k = 0; k < 300; ++k) {
    world.step(still, 0.02);
    ASSERT_GE(world.positions().col(0).minCoeff(), 0.0);
    ASSERT_LE(world.positions().col(0).maxCoeff(), 2.0);
    ASSERT_GE(world.positions().col(1).minCoeff(), 0.0);
    ASSERT_LE(world.positions().col(1).maxCoeff(), 1.0);
  }
  // Reflection conserves mass without piling up at the walls: the mean of a uniform.
  EXPECT_NEAR(world.positions().col(0).mean(), 1.0, 0.05);
  EXPECT_NEAR(world.positions().col(1).mean(), 0.5, 0.03);
}

TEST(PointWorld, FrozenRobotsStopWhileOthersMoveOn) {
  const PointArray start = PointArray::Constant(3, 2, 0.5);
  PointWorld world({1.0, 1.0}, start, 1e-3, 5);
  PointArray v = PointArray::Constant(3, 2, 0.1);
  world.step(v, 0.02);
  EXPECT_FALSE(world.isFrozen(1));
  world.freezeRobot(1);
  EXPECT_TRUE(world.isFrozen(1));
  const PointArray before = world.positions();
  for (int k = 0; k < 10; ++k) world.step(v, 0.02);
  EXPECT_EQ(world.positions().row(1), before.row(1));  // no drift, no noise
  EXPECT_EQ(world.velocities().row(1), Eigen::RowVector2d::Zero().eval());
  EXPECT_NE(world.positions().row(0), before.row(0));
  EXPECT_THROW(world.freezeRobot(3), ContractError);
}

TEST(PointWorld, SeededAndValidated) {
  const PointArray start = PointArray::Constant(10, 2, 0.5);
  PointWorld a({1.0, 1.0}, start, 1e-3, 9), b({1.0, 1.0}, start, 1e-3, 9), c({1.0, 1.0}, start, 1e-3, 10);
  const PointArray still = PointArray::Zero(10, 2);
  a.step(still, 0.02);
  b.step(still, 0.02);
  c.step(still, 0.02);
  EXPECT_EQ(a.positions(), b.positions());
  EXPECT_NE(a.positions(), c.positions());
  EXPECT_THROW(PointWorld({0.0, 1.0}, start, 1e-3, 1), InputError);
  EXPECT_THROW(PointWorld({1.0, 1.0}, start, -1.0, 1), InputError);
  EXPECT_THROW(PointWorld({1.0, 1.0}, PointArray::Constant(1, 2, 1.5), 0.0, 1), InputError);
  EXPECT_THROW(a.step(PointArray::Zero(3, 2), 0.02), ContractError);
  EXPECT_THROW(a.step(still, 0.0), ContractError);
}


// Large N (>= kParallelMinRobots): per-chunk noise streams on the default pool. The positions
// must not depend on the thread count, and the noise must still diffuse with sigma.
TEST(PointWorldParallel, IdenticalForOneAndTwoThreadsAndDiffusesWithSigma) {
  swarm::test::ThreadCountGuard threads;
  const int n = PointWorld::kParallelMinRobots + 12345;  // a partial last chunk
  const double sigma = 1e-4, dt = 0.02;
  const PointArray start = PointArray::Constant(n, 2, 0.5);
  PointArray v = PointArray::Constant(n, 2, 0.001);
  PointArray result[2];
  for (const int thread_count : {1, 2}) {
    threads.set(thread_count);
    PointWorld world({1.0, 1.0}, start, sigma, 11);
    world.freezeRobot(5);
    for (int k = 0; k < 50; ++k) world.step(v, dt);
    result[thread_count - 1] = world.positions();
    EXPECT_EQ(world.positions().row(5), start.row(5));
  }
  EXPECT_EQ(result[0], result[1]);
  const PointArray drift = (result[0].rowwise() - Eigen::RowVector2d(0.5 + 0.001 * 50 * dt, 0.5 + 0.001 * 50 * dt)).eval();
  const double ratio = drift.rowwise().squaredNorm().mean() / (4 * sigma * 50 * dt);
  EXPECT_NEAR(ratio, 1.0, 0.02);
  EXPECT_NEAR(drift.col(0).mean(), 0.0, 1e-4);
}

}  // namespace
}  // namespace swarm::engine

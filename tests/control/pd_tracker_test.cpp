#include <swarm/common/parallel.hpp>
#include <swarm/common/rng.hpp>
#include <swarm/control/pd_tracker.hpp>

#include <gtest/gtest.h>

#include <cmath>

#include "../common/thread_count_guard.hpp"

namespace swarm::control {
namespace {

TEST(PdTrackerTest, ProportionalForceOnTheFirstCall) {
  const PdGains gains{20.0, 0.5};
  PdTrackerState state;
  PointArray v_ref(1, 2), v(1, 2), f(1, 2);
  v_ref << 1.0, -0.5;
  v << 0.0, 0.0;
  computeTrackerForces(gains, ScalarArray::Constant(1, 2.0), ScalarArray::Constant(1, INFINITY),
                       v_ref, v, 0.01, state, f);
  // de/dt = 0 on the first call: F = m kp e.
  EXPECT_DOUBLE_EQ(f(0, 0), 2.0 * 20.0 * 1.0);
  EXPECT_DOUBLE_EQ(f(0, 1), 2.0 * 20.0 * -0.5);
}

TEST(PdTrackerTest, DerivativeUsesTheChangeInErrorPerSubstep) {
  const PdGains gains{10.0, 0.2};
  const double h = 0.005;
  PdTrackerState state;
  PointArray v_ref(1, 2), v(1, 2), f(1, 2);
  v_ref << 1.0, 0.0;
  v << 0.0, 0.0;
  const ScalarArray m = ScalarArray::Constant(1, 1.5), cap = ScalarArray::Constant(1, INFINITY);
  computeTrackerForces(gains, m, cap, v_ref, v, h, state, f);
  v << 0.4, 0.1;  // e: (1, 0) -> (0.6, -0.1)
  computeTrackerForces(gains, m, cap, v_ref, v, h, state, f);
  EXPECT_NEAR(f(0, 0), 1.5 * (10.0 * 0.6 + 0.2 / h * (0.6 - 1.0)), 1e-12);
  EXPECT_NEAR(f(0, 1), 1.5 * (10.0 * -0.1 + 0.2 / h * (-0.1 - 0.0)), 1e-12);
}

TEST(PdTrackerTest, SaturationCapsMagnitudeAndKeepsDirection) {
  PdTrackerState state;
  PointArray v_ref(2, 2), v = PointArray::Zero(2, 2), f(2, 2);
  v_ref << 3.0, 4.0, 0.03, 0.04;
  ScalarArray cap(2);
  cap << 1.0, 1.0;
  computeTrackerForces(PdGains{20.0, 0.0}, ScalarArray::Constant(2, 1.0), cap, v_ref, v, 0.01, state, f);
  EXPECT_NEAR(std::hypot(f(0, 0), f(0, 1)), 1.0, 1e-12);
  EXPECT_NEAR(f(0, 0), 0.6, 1e-12);
  EXPECT_NEAR(f(0, 1), 0.8, 1e-12);
  EXPECT_NEAR(f(1, 0), 0.6, 1e-12);  // 20 * 0.05 = 1 N: exactly at the cap, untouched
  EXPECT_NEAR(f(1, 1), 0.8, 1e-12);
}

TEST(PdTrackerTest, ValidateGainsRejectsUnstableOrInvalidGains) {
  EXPECT_NO_THROW(validateGains(PdGains{20.0, 0.0}, 0.01));
  EXPECT_THROW(validateGains(PdGains{0.0, 0.0}, 0.01), InputError);
  EXPECT_THROW(validateGains(PdGains{20.0, -0.1}, 0.01), InputError);
  EXPECT_THROW(validateGains(PdGains{20.0, 0.0}, 0.0), InputError);
  EXPECT_THROW(validateGains(PdGains{300.0, 0.0}, 0.01), InputError);  // kp h = 3 > 2
  EXPECT_THROW(validateGains(PdGains{20.0, 1.0}, 0.01), InputError);   // kd = 1
}

TEST(PdTrackerTest, ForcesAreIdenticalForOneAndTwoThreads) {
  const int n = 40000;  // several fixed chunks
  Rng rng(5);
  PointArray v_ref(n, 2), v(n, 2);
  for (int i = 0; i < n; ++i) v_ref.row(i) << rng.normal(), rng.normal(), v.row(i) << rng.normal(), rng.normal();
  const ScalarArray mass = ScalarArray::Constant(n, 0.01), limit = ScalarArray::Constant(n, 0.02);
  const PdGains gains{20.0, 0.2};
  PdTrackerState state_one, state_two;
  PointArray one(n, 2), two(n, 2);
  test::ThreadCountGuard threads;
  threads.set(1);
  for (int k = 0; k < 2; ++k) computeTrackerForces(gains, mass, limit, v_ref, v, 0.005, state_one, one);
  threads.set(2);
  for (int k = 0; k < 2; ++k) computeTrackerForces(gains, mass, limit, v_ref, v, 0.005, state_two, two);
  EXPECT_TRUE(one == two);
  EXPECT_TRUE(state_one.previous_error_m_per_s == state_two.previous_error_m_per_s);
  EXPECT_LE(one.rowwise().norm().maxCoeff(), 0.02 * (1 + 1e-12));
}

}  // namespace
}  // namespace swarm::control

#include <swarm/common/parallel.hpp>
#include <swarm/common/rng.hpp>
#include <swarm/control/feedback_field.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <numbers>

#include "../common/thread_count_guard.hpp"
#include "alloc_counter.hpp"

namespace swarm::control {
namespace {

constexpr double kPi = std::numbers::pi;

GridField sample(const Grid& g, const std::function<double(double, double)>& f) {
  GridField out(g.ny, g.nx);
  for (int iy = 0; iy < g.ny; ++iy)
    for (int ix = 0; ix < g.nx; ++ix) out(iy, ix) = f(g.cellCenterX(ix), g.cellCenterY(iy));
  return out;
}

TEST(FeedbackFieldTest, ZeroWhenTheEstimateEqualsTheTargetWithoutDiffusion) {
  const Grid g{40, 30, 1.3, 1.0};
  const GridField p = sample(g, [](double x, double y) { return 1.0 + 0.5 * std::sin(3 * x) * y; });
  GridField vx, vy;
  FieldScratch scratch;
  computeFeedbackField(g, p, p, FeedbackParams{0.03, 0.0}, vx, vy, scratch);
  EXPECT_LT(vx.cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT(vy.cwiseAbs().maxCoeff(), 1e-15);
}

TEST(FeedbackFieldTest, PointsDownTheGradientOfTheDifference) {
  // p_hat rises linearly in x over a uniform target: robots must move to -x, at
  // v = -alpha dp/dx / p_hat exactly (differences are exact for linear fields).
  const Grid g{32, 16, 1.0, 0.5};
  const GridField p_hat = sample(g, [](double x, double) { return 1.0 + 0.5 * x; });
  const GridField p_star = GridField::Constant(g.ny, g.nx, 2.0);
  GridField vx, vy;
  FieldScratch scratch;
  const double alpha = 0.03;
  computeFeedbackField(g, p_hat, p_star, FeedbackParams{alpha, 0.0}, vx, vy, scratch);
  for (int iy = 0; iy < g.ny; ++iy)
    for (int ix = 0; ix < g.nx; ++ix) {
      EXPECT_NEAR(vx(iy, ix), -alpha * 0.5 / p_hat(iy, ix), 1e-14);
      EXPECT_NEAR(vy(iy, ix), 0.0, 1e-14);
    }
  // Diffusion (sigma) pushes back up the gradient: v = -(alpha - sigma) dp/dx / p_hat.
  computeFeedbackField(g, p_hat, p_star, FeedbackParams{alpha, 0.01}, vx, vy, scratch);
  EXPECT_NEAR(vx(3, 5), -(alpha - 0.01) * 0.5 / p_hat(3, 5), 1e-14);
}

// Max gradient error of f = cos(pi x / W) sin(2 pi y / H) + x^2 y on an n-cell grid, walls included.
double gradientError(int n) {
  const Grid g{n, n, 1.5, 0.8};
  const double w = g.width_m, h = g.height_m;
  const GridField f = sample(g, [&](double x, double y) {
    return std::cos(kPi * x / w) * std::sin(2 * kPi * y / h) + x * x * y;
  });
  const GridField fx = sample(g, [&](double x, double y) {
    return -kPi / w * std::sin(kPi * x / w) * std::sin(2 * kPi * y / h) + 2 * x * y;
  });
  const GridField fy = sample(g, [&](double x, double y) {
    return 2 * kPi / h * std::cos(kPi * x / w) * std::cos(2 * kPi * y / h) + x * x;
  });
  GridField dx, dy;
  computeGradient(g, f, dx, dy);
  return std::max((dx - fx).cwiseAbs().maxCoeff(), (dy - fy).cwiseAbs().maxCoeff());
}

TEST(FeedbackFieldTest, GradientIsSecondOrderEverywhere) {
  const double coarse = gradientError(32), fine = gradientError(64);
  EXPECT_LT(coarse, 0.2);
  const double order = std::log2(coarse / fine);
  EXPECT_GT(order, 1.8);
  EXPECT_LT(order, 2.3);
}

TEST(FeedbackFieldTest, GradientOnATwoCellAxisIsTheOneSidedDifference) {
  const Grid g{2, 3, 1.0, 3.0};
  GridField f(3, 2);
  f << 0, 1, 2, 3, 4, 5;
  GridField dx, dy;
  computeGradient(g, f, dx, dy);
  EXPECT_EQ(dx, GridField::Constant(3, 2, 2.0));  // (f1 - f0) / 0.5 m
  EXPECT_EQ(dy, GridField::Constant(3, 2, 2.0));  // rows 2 apart per 1 m
}

TEST(FeedbackFieldTest, FieldMatchesTheAnalyticLawToSecondOrder) {
  // p_hat and p_star smooth: compare with the law evaluated on analytic gradients.
  const double alpha = 0.05, sigma = 0.002;
  const auto maxError = [&](int n) {
    const Grid g{n, n, 1.0, 1.0};
    const auto ph = [](double x, double y) { return 1.0 + 0.4 * std::cos(kPi * x) * std::cos(kPi * y); };
    const auto ps = [](double x, double y) { return 1.0 + 0.3 * std::cos(2 * kPi * x) + 0.2 * y * y; };
    GridField vx, vy;
    FieldScratch scratch;
    computeFeedbackField(g, sample(g, ph), sample(g, ps), FeedbackParams{alpha, sigma}, vx, vy, scratch);
    const GridField ex = sample(g, [&](double x, double y) {
      const double dph = -0.4 * kPi * std::sin(kPi * x) * std::cos(kPi * y);
      const double dps = -0.6 * kPi * std::sin(2 * kPi * x);
      return -(alpha * (dph - dps) - sigma * dph) / ph(x, y);
    });
    const GridField ey = sample(g, [&](double x, double y) {
      const double dph = -0.4 * kPi * std::cos(kPi * x) * std::sin(kPi * y);
      const double dps = 0.4 * y;
      return -(alpha * (dph - dps) - sigma * dph) / ph(x, y);
    });
    return std::max((vx - ex).cwiseAbs().maxCoeff(), (vy - ey).cwiseAbs().maxCoeff());
  };
  const double coarse = maxError(32), fine = maxError(64);
  EXPECT_LT(coarse, 1e-3);
  EXPECT_GT(std::log2(coarse / fine), 1.8);
}

TEST(FeedbackFieldTest, BilinearSamplingIsExactForLinearFields) {
  const Grid g{20, 12, 2.0, 1.2};
  const auto fx = [](double x, double y) { return 1.0 + 2.0 * x + 3.0 * y; };
  const auto fy = [](double x, double y) { return -x + 0.5 * y; };
  const GridField vx = sample(g, fx), vy = sample(g, fy);
  Rng rng(3);
  PointArray p(200, 2), v;
  for (int i = 0; i < 200; ++i)
    p.row(i) << rng.uniform(-0.1, g.width_m + 0.1), rng.uniform(-0.1, g.height_m + 0.1);
  EXPECT_EQ(sampleVelocityTargets(g, vx, vy, p, INFINITY, v), 0);
  for (int i = 0; i < 200; ++i) {
    // Outside the outermost cell centres the sample is clamped to them.
    const double x = std::clamp(p(i, 0), g.cellCenterX(0), g.cellCenterX(g.nx - 1));
    const double y = std::clamp(p(i, 1), g.cellCenterY(0), g.cellCenterY(g.ny - 1));
    EXPECT_NEAR(v(i, 0), fx(x, y), 1e-12);
    EXPECT_NEAR(v(i, 1), fy(x, y), 1e-12);
  }
}

TEST(FeedbackFieldTest, SpeedLimitKeepsDirectionAndCountsLimitedRobots) {
  const Grid g{8, 8, 1.0, 1.0};
  GridField vx = GridField::Constant(8, 8, 3.0), vy = GridField::Constant(8, 8, -4.0);
  vx.rightCols(4).setConstant(0.3);  // robots on the right half are slow: 0.5 m/s
  vy.rightCols(4).setConstant(-0.4);
  PointArray p(3, 2), v;
  p << 0.1, 0.5, 0.2, 0.2, 0.9, 0.5;
  EXPECT_EQ(sampleVelocityTargets(g, vx, vy, p, 1.0, v), 2);
  EXPECT_NEAR(v(0, 0), 0.6, 1e-15);
  EXPECT_NEAR(v(0, 1), -0.8, 1e-15);
  EXPECT_NEAR(v(2, 0), 0.3, 1e-15);  // under the limit: untouched
  EXPECT_NEAR(v(2, 1), -0.4, 1e-15);
  EXPECT_EQ(sampleVelocityTargets(g, vx, vy, p, INFINITY, v), 0);
  EXPECT_NEAR(v(0, 0), 3.0, 1e-15);
  EXPECT_THROW(sampleVelocityTargets(g, vx, vy, p, 0.0, v), ContractError);
  EXPECT_THROW(sampleVelocityTargets(g, vx, vy, p, NAN, v), ContractError);
}

TEST(FeedbackFieldTest, HotPathAllocatesNothingAfterTheFirstCall) {
  const Grid g{64, 64, 1.0, 1.0};
  const GridField p_hat = sample(g, [](double x, double y) { return 1.0 + 0.5 * x * y; });
  const GridField p_star = GridField::Constant(64, 64, 1.0);
  GridField vx, vy;
  FieldScratch scratch;
  PointArray p = PointArray::Constant(1024, 2, 0.4), v;
  computeFeedbackField(g, p_hat, p_star, FeedbackParams{}, vx, vy, scratch);
  sampleVelocityTargets(g, vx, vy, p, 1.0, v);
  const double* buffers[] = {vx.data(), vy.data(), scratch.grad_x.data(), scratch.grad_y.data(), v.data()};
  EXPECT_EQ(test::countAllocations([&] {
              computeFeedbackField(g, p_hat, p_star, FeedbackParams{}, vx, vy, scratch);
              sampleVelocityTargets(g, vx, vy, p, 1.0, v);
            }),
            0u);
  const double* after[] = {vx.data(), vy.data(), scratch.grad_x.data(), scratch.grad_y.data(), v.data()};
  for (int k = 0; k < 5; ++k) EXPECT_EQ(buffers[k], after[k]) << k;
}

TEST(FeedbackFieldTest, RejectsMismatchedFields) {
  const Grid g{8, 8, 1.0, 1.0};
  GridField vx, vy;
  FieldScratch scratch;
  EXPECT_THROW(computeFeedbackField(g, GridField::Ones(8, 7), GridField::Ones(8, 8), FeedbackParams{},
                                    vx, vy, scratch),
               ContractError);
  PointArray p = PointArray::Constant(2, 2, 0.5), v;
  p(1, 0) = NAN;
  EXPECT_THROW(sampleVelocityTargets(g, g.zeros(), g.zeros(), p, 1.0, v), ContractError);
}

// A field with components uniform in [-amplitude, amplitude] m/s, and uniform robot positions.
void fillRandomField(const Grid& g, double amplitude, Rng& rng, GridField& vx, GridField& vy) {
  vx = g.zeros();
  vy = g.zeros();
  for (Eigen::Index k = 0; k < vx.size(); ++k) {
    vx.data()[k] = rng.uniform(-amplitude, amplitude);
    vy.data()[k] = rng.uniform(-amplitude, amplitude);
  }
}

PointArray randomPositions(const Grid& g, int n, Rng& rng) {
  PointArray p(n, 2);
  for (int i = 0; i < n; ++i) p.row(i) << rng.uniform(0, g.width_m), rng.uniform(0, g.height_m);
  return p;
}

TEST(FeedbackFieldTest, SamplingIsIdenticalForOneAndTwoThreads) {
  // 50,000 robots span several fixed chunks, so two threads really split the work.
  const Grid grid{32, 24, 1.0, 0.75};
  GridField vx, vy;
  Rng rng(11);
  fillRandomField(grid, 2.0, rng, vx, vy);
  const PointArray positions = randomPositions(grid, 50000, rng);
  PointArray one(50000, 2), two(50000, 2);
  test::ThreadCountGuard threads;
  threads.set(1);
  const int limited_one = sampleVelocityTargets(grid, vx, vy, positions, 1.0, one);
  threads.set(2);
  const int limited_two = sampleVelocityTargets(grid, vx, vy, positions, 1.0, two);
  EXPECT_GT(limited_one, 0);
  EXPECT_EQ(limited_one, limited_two);
  EXPECT_TRUE(one == two);
}

// The blocked, vectorised sampler against a one-robot-at-a-time reference written from the
// definitions (bilinear weights between the four surrounding cell centres, clamped at the
// outermost centres; speed capped with std::hypot). 1,000 robots: 15 full blocks and a partial.
TEST(FeedbackFieldTest, SamplingMatchesAPerRobotReference) {
  const Grid grid{20, 15, 2.0, 1.5};
  GridField vx, vy;
  Rng rng(12);
  fillRandomField(grid, 3.0, rng, vx, vy);
  const int n = 1000;
  PointArray positions = randomPositions(grid, n, rng);
  positions.row(0) << 0.0, 0.0;  // corners and edges: clamped to the outermost centres
  positions.row(1) << 2.0, 1.5;
  const double max_speed = 2.0;
  PointArray targets(n, 2);
  const int limited = sampleVelocityTargets(grid, vx, vy, positions, max_speed, targets);
  int expected_limited = 0;
  for (int i = 0; i < n; ++i) {
    const auto axis = [](double v, double d, int cells, int& lo, double& t) {
      const double u = std::min(std::max(v / d - 0.5, 0.0), cells - 1.0);
      lo = std::min(static_cast<int>(std::floor(u)), cells - 2);
      t = u - lo;
    };
    int ix = 0, iy = 0;
    double tx = 0, ty = 0;
    axis(positions(i, 0), grid.dx(), grid.nx, ix, tx);
    axis(positions(i, 1), grid.dy(), grid.ny, iy, ty);
    const auto at = [&](const GridField& f) {
      return (1 - ty) * ((1 - tx) * f(iy, ix) + tx * f(iy, ix + 1)) +
             ty * ((1 - tx) * f(iy + 1, ix) + tx * f(iy + 1, ix + 1));
    };
    double ux = at(vx), uy = at(vy);
    const double speed = std::hypot(ux, uy);
    if (speed > max_speed) {
      ux *= max_speed / speed;
      uy *= max_speed / speed;
      ++expected_limited;
    }
    ASSERT_NEAR(targets(i, 0), ux, 1e-12) << "robot " << i;
    ASSERT_NEAR(targets(i, 1), uy, 1e-12) << "robot " << i;
  }
  EXPECT_GT(expected_limited, 100);
  EXPECT_LT(expected_limited, 900);
  EXPECT_EQ(limited, expected_limited);
}

}  // namespace
}  // namespace swarm::control

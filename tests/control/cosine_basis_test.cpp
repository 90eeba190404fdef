// control/cosine_basis: a robot's reflected kernel as a Neumann cosine series, checked against the
// direct sum over mirror images, the grid KDE, finite differences and a numerical integral.
#include <swarm/common/rng.hpp>
#include <swarm/control/cosine_basis.hpp>
#include <swarm/control/kde.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

namespace swarm::control {
namespace {

// The reflected Gaussian with mirror images n = -3 .. 3 on both sides, written out from the
// definition (the image at 2nL + X and 2nL - X of a sample X on [0, L]).
double reflectedKernel(double x, double y, double X, double Y, double w, double h, double bw) {
  const auto axis = [bw](double u, double U, double length) {
    double sum = 0.0;
    for (int n = -3; n <= 3; ++n)
      for (const double image : {2.0 * n * length + U, 2.0 * n * length - U})
        sum += std::exp(-0.5 * (u - image) * (u - image) / (bw * bw)) / (std::sqrt(2.0 * std::numbers::pi) * bw);
    return sum;
  };
  return axis(x, X, w) * axis(y, Y, h);
}

TEST(CosineBasis, KernelIsTheReflectedGaussianWithAllItsImages) {
  const double w = 1.0, h = 0.7, bw = 0.06;
  const CosineBasis basis(w, h, bw, 1e-13);
  std::vector<double> c(static_cast<std::size_t>(basis.size()));
  Rng rng(4);
  for (int trial = 0; trial < 20; ++trial) {
    const double X = rng.uniform(0, w), Y = rng.uniform(0, h);
    basis.kernelCoefficients(X, Y, c.data());
    for (int probe = 0; probe < 20; ++probe) {
      const double x = rng.uniform(0, w), y = rng.uniform(0, h);
      double value = 0, dx = 0, dy = 0;
      basis.evaluate(c.data(), x, y, value, dx, dy);
      const double exact = reflectedKernel(x, y, X, Y, w, h, bw);
      EXPECT_NEAR(value, exact, 1e-9 * reflectedKernel(X, Y, X, Y, w, h, bw)) << X << "," << Y << " at " << x << "," << y;
    }
  }
}

TEST(CosineBasis, EveryKernelHasMassOne) {
  const CosineBasis basis(2.0, 1.0, 0.05, 1e-2);
  std::vector<double> c(static_cast<std::size_t>(basis.size()));
  basis.kernelCoefficients(0.3, 0.9, c.data());
  EXPECT_DOUBLE_EQ(basis.mass(c.data()), 1.0);
}

// The mode count follows ln(1/tol) W H / (2 pi h^2) (an ellipse of modes), 385 at the paper's setup.
TEST(CosineBasis, ModeCountFollowsTheEllipse) {
  const CosineBasis paper(1.0, 1.0, 0.045, 1e-2);
  EXPECT_NEAR(paper.size(), std::log(100.0) / (2 * std::numbers::pi * 0.045 * 0.045), 0.1 * paper.size());
  EXPECT_EQ(paper.size(), 384);  // lattice points (k, l) in the ellipse
  EXPECT_EQ(paper.k(0), 0);
  EXPECT_EQ(paper.l(0), 0);
}

// The mean of N truncated kernels against the grid KDE of the same robots (first images only, as
// control/kde.cpp): the error falls with the tolerance to the KDE's own image truncation.
TEST(CosineBasis, TheMeanOfTheKernelsIsTheGridKdeUpToTheTruncation) {
  const Grid grid{64, 64, 1.0, 1.0};
  const double bw = 0.045;
  Rng rng(7);
  PointArray x(300, 2);
  for (int i = 0; i < 300; ++i) x.row(i) << rng.uniform(), rng.uniform();
  GridField kde;
  estimateDensityExact(grid, bw, x, kde);
  double previous = INFINITY;
  for (const double tolerance : {1e-2, 1e-4, 1e-8}) {
    const CosineBasis basis(1.0, 1.0, bw, tolerance);
    std::vector<double> mean(static_cast<std::size_t>(basis.size()), 0.0);
    for (int i = 0; i < 300; ++i) basis.addKernelCoefficients(x(i, 0), x(i, 1), 1.0 / 300, mean.data());
    GridField series;
    basis.evaluateOnGrid(mean.data(), grid, series);
    const double error = (series - kde).norm() / kde.norm();
    EXPECT_LT(error, previous) << tolerance;
    previous = error;
  }
  EXPECT_LT(previous, 1e-6);
}

TEST(CosineBasis, GradientMatchesFiniteDifferences) {
  const CosineBasis basis(1.5, 1.0, 0.08, 1e-6);
  std::vector<double> c(static_cast<std::size_t>(basis.size()), 0.0);
  basis.addKernelCoefficients(0.4, 0.3, 0.5, c.data());
  basis.addKernelCoefficients(1.1, 0.8, 0.5, c.data());
  for (const auto& [x, y] : {std::pair{0.5, 0.5}, std::pair{1.0, 0.2}, std::pair{0.05, 0.95}}) {
    double v, gx, gy, vp, vm, unused;
    basis.evaluate(c.data(), x, y, v, gx, gy);
    const double e = 1e-6;
    basis.evaluate(c.data(), x + e, y, vp, unused, unused);
    basis.evaluate(c.data(), x - e, y, vm, unused, unused);
    EXPECT_NEAR(gx, (vp - vm) / (2 * e), 1e-5 * std::abs(gx) + 1e-6);
    basis.evaluate(c.data(), x, y + e, vp, unused, unused);
    basis.evaluate(c.data(), x, y - e, vm, unused, unused);
    EXPECT_NEAR(gy, (vp - vm) / (2 * e), 1e-5 * std::abs(gy) + 1e-6);
  }
}

// Parseval against a midpoint integral of the squared difference on a fine grid.
TEST(CosineBasis, ParsevalDistanceMatchesTheIntegral) {
  const CosineBasis basis(1.0, 0.5, 0.1, 1e-3);
  std::vector<double> a(static_cast<std::size_t>(basis.size())), b(a.size());
  basis.kernelCoefficients(0.2, 0.1, a.data());
  basis.kernelCoefficients(0.7, 0.4, b.data());
  const Grid fine{400, 200, 1.0, 0.5};
  GridField fa, fb;
  basis.evaluateOnGrid(a.data(), fine, fa);
  basis.evaluateOnGrid(b.data(), fine, fb);
  const double integral = (fa - fb).squaredNorm() * fine.cellArea();
  EXPECT_NEAR(basis.l2DistanceSquared(a.data(), b.data()), integral, 1e-6 * integral);
  std::vector<double> twice(a.size());
  for (std::size_t m = 0; m < a.size(); ++m) twice[m] = 2 * a[m];
  EXPECT_NEAR(basis.normalisedL2DistanceSquared(twice.data(), a.data()), 0.0, 1e-20);
}

// The exact bin masses of a series against the midpoint rule on a fine grid (each bin's 200 x 100
// cells summed), for two robots' kernels near a wall and a corner; they add up to the mass.
TEST(CosineRectangleMasses, AreTheSeriesIntegralsOverTheBins) {
  const CosineBasis basis(1.0, 0.5, 0.07, 1e-4);
  std::vector<double> c(static_cast<std::size_t>(basis.size()), 0.0);
  basis.addKernelCoefficients(0.03, 0.2, 0.7, c.data());
  basis.addKernelCoefficients(0.8, 0.46, 0.3, c.data());
  const CosineRectangleMasses bins(basis, 8, 4);
  std::vector<double> masses(static_cast<std::size_t>(bins.binCount()));
  bins.masses(c.data(), masses.data());
  const Grid fine{1600, 400, 1.0, 0.5};
  GridField f;
  basis.evaluateOnGrid(c.data(), fine, f);
  double total = 0.0;
  for (int by = 0; by < 4; ++by)
    for (int bx = 0; bx < 8; ++bx) {
      const double reference = f.block(by * 100, bx * 200, 100, 200).sum() * fine.cellArea();
      EXPECT_NEAR(masses[static_cast<std::size_t>(by * 8 + bx)], reference, 2e-5) << bx << ", " << by;
      total += masses[static_cast<std::size_t>(by * 8 + bx)];
    }
  EXPECT_NEAR(total, basis.mass(c.data()), 1e-12);
  EXPECT_GT(masses[8 * 1 + 0], 0.1) << "the wall robot's mass sits in its bin";
  EXPECT_THROW(CosineRectangleMasses(basis, 0, 4), InputError);
}

TEST(CosineBasis, RejectsBadInputNamingIt) {
  EXPECT_THROW(CosineBasis(0.0, 1.0, 0.1, 1e-2), InputError);
  EXPECT_THROW(CosineBasis(1.0, 1.0, -0.1, 1e-2), InputError);
  EXPECT_THROW(CosineBasis(1.0, 1.0, 0.1, 1.5), InputError);
  try {
    CosineBasis(10.0, 10.0, 0.001, 1e-2);
    FAIL() << "a basis of millions of modes was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("raise the bandwidth"), std::string::npos) << e.what();
  }
  // Issue 25: a bandwidth far below the arena's size counted its modes in int first (overflow).
  EXPECT_THROW(CosineBasis(1e9, 1e9, 1e-9, 1e-2), InputError);
}

}  // namespace
}  // namespace swarm::control

#include <swarm/common/parallel.hpp>
#include <swarm/common/rng.hpp>
#include <swarm/control/kde.hpp>

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>

#include "../common/thread_count_guard.hpp"
#include "alloc_counter.hpp"

namespace swarm::control {
namespace {

constexpr double kPi = std::numbers::pi;

PointArray uniformSamples(const Grid& g, int n, std::uint64_t seed) {
  Rng rng(seed);
  PointArray p(n, 2);
  for (int i = 0; i < n; ++i) p.row(i) << rng.uniform(0.0, g.width_m), rng.uniform(0.0, g.height_m);
  return p;
}

double clampTo(double v, double hi) { return std::min(std::max(v, 0.0), hi); }

PointArray clusteredSamples(const Grid& g, int n, std::uint64_t seed) {
  Rng rng(seed);
  PointArray p(n, 2);
  for (int i = 0; i < n; ++i) {
    // Half in a tight cluster mid-arena, half in one near a corner.
    const bool corner = i % 2 == 1;
    const double cx = corner ? 0.05 * g.width_m : 0.5 * g.width_m;
    const double cy = corner ? 0.95 * g.height_m : 0.4 * g.height_m;
    p.row(i) << clampTo(cx + 0.02 * rng.normal(), g.width_m), clampTo(cy + 0.02 * rng.normal(), g.height_m);
  }
  return p;
}

PointArray nearWallSamples(const Grid& g, int n, std::uint64_t seed) {
  Rng rng(seed);
  PointArray p(n, 2);
  for (int i = 0; i < n; ++i) {
    const double t = rng.uniform(), gap = rng.uniform(0.0, 0.01);
    switch (i % 4) {
      case 0: p.row(i) << gap, t * g.height_m; break;
      case 1: p.row(i) << g.width_m - gap, t * g.height_m; break;
      case 2: p.row(i) << t * g.width_m, gap; break;
      default: p.row(i) << t * g.width_m, g.height_m - gap; break;
    }
  }
  return p;
}

// The tests of this first section claim the truncated method: they force it, since the automatic
// choice bins from a few thousand robots (N = 2,000 on a 64 x 48 grid is already binned).
const KdeOptions kTruncated{KdeMethod::Truncated, 4};

double relativeError(const GridField& fast, const GridField& exact) {
  return (fast - exact).cwiseAbs().maxCoeff() / exact.cwiseAbs().maxCoeff();
}

void expectFastMatchesExact(const Grid& g, double h, const PointArray& p) {
  KernelDensityEstimator kde(g, h, static_cast<int>(p.rows()), kTruncated);
  GridField fast, exact;
  kde.estimate(p, fast);
  ASSERT_EQ(kde.lastMethod(), KdeMethod::Truncated);
  estimateDensityExact(g, h, p, exact);
  ASSERT_EQ(fast.rows(), g.ny);
  ASSERT_EQ(fast.cols(), g.nx);
  EXPECT_LT(relativeError(fast, exact), kKdeRelativeErrorBound);
}

TEST(KdeTest, FastMatchesExactForRandomSamples) {
  const Grid g{64, 64, 1.0, 1.0};
  expectFastMatchesExact(g, 0.045, uniformSamples(g, 400, 1));
}

TEST(KdeTest, FastMatchesExactForClusteredSamples) {
  const Grid g{64, 64, 1.0, 1.0};
  expectFastMatchesExact(g, 0.045, clusteredSamples(g, 400, 2));
  expectFastMatchesExact(g, 0.02, clusteredSamples(g, 400, 3));
}

TEST(KdeTest, FastMatchesExactNearWallsOnANonSquareGrid) {
  const Grid g{80, 48, 2.0, 1.2};
  expectFastMatchesExact(g, 0.06, nearWallSamples(g, 400, 4));
  expectFastMatchesExact(g, 0.06, clusteredSamples(g, 300, 5));
}

TEST(KdeTest, FastMatchesExactWhenTheKernelIsWiderThanTheArena) {
  // The truncated window covers the whole axis and the images overlap heavily.
  const Grid g{20, 33, 0.5, 0.8};
  expectFastMatchesExact(g, 0.4, uniformSamples(g, 50, 6));
}

// The truncated method's sum taken directly: every (robot, image, cell) term of its window (a cell
// within 6 h of the image along both axes, reach capped at 4 arena sides), exp evaluated per term.
// Differs from the fast estimate only by rounding.
GridField truncatedDirect(const Grid& g, double h, const PointArray& p) {
  const double reach = std::min(6.0 * h, 4.0 * std::max(g.width_m, g.height_m));
  GridField d = GridField::Zero(g.ny, g.nx);
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    const double x = p(i, 0), y = p(i, 1);
    const double images_x[3] = {x, -x, 2.0 * g.width_m - x};
    const double images_y[3] = {y, -y, 2.0 * g.height_m - y};
    for (int iy = 0; iy < g.ny; ++iy)
      for (int ix = 0; ix < g.nx; ++ix) {
        const double cx = g.cellCenterX(ix), cy = g.cellCenterY(iy);
        double wx = 0.0, wy = 0.0;
        for (const double sx : images_x)
          if (std::abs(cx - sx) <= reach) wx += std::exp(-0.5 * (cx - sx) * (cx - sx) / (h * h));
        for (const double sy : images_y)
          if (std::abs(cy - sy) <= reach) wy += std::exp(-0.5 * (cy - sy) * (cy - sy) / (h * h));
        d(iy, ix) += wx * wy;
      }
  }
  d *= 1.0 / (2.0 * kPi * static_cast<double>(p.rows()) * h * h);
  return d;
}

// A named set of samples on a grid, at a bandwidth.
struct SampleCase {
  const char* name;
  Grid grid;
  double h;
  PointArray p;
};

// Against the same truncated sum evaluated term by term, only rounding is left. Every term is
// positive; each 1-D weight is e^(-u0^2/2) e^(-u0 d m) q[m], the power taken by at most L/8 + 3
// products (L <= 35 cells here), and an exponent of at most 18 in magnitude carries ~16 ulp of its
// argument's rounding: a few tens of ulp a term. Summing N positive terms adds at most N ulp of the
// sum, in each of the two sums. With N <= 1,024 that is below 3e-13 of the largest cell, so 1e-12
// holds and still catches a wrong weight (one term wrong by 1e-9 of the peak fails it).
TEST(KdeTest, TruncatedIsItsOwnSumTakenTermByTermUpToRounding) {
  const Grid paper{64, 64, 1.0, 1.0};
  const Grid wide{80, 48, 2.0, 1.2};
  const Grid small{20, 33, 0.5, 0.8};
  const SampleCase cases[] = {{"paper, uniform, 2 chunks", paper, 0.045, uniformSamples(paper, 1024, 40)},
                        {"paper, clustered", paper, 0.02, clusteredSamples(paper, 300, 41)},
                        {"near walls, 80 x 48", wide, 0.06, nearWallSamples(wide, 400, 42)},
                        {"kernel wider than the arena", small, 0.4, uniformSamples(small, 50, 43)}};
  for (const SampleCase& c : cases) {
    KernelDensityEstimator kde(c.grid, c.h, static_cast<int>(c.p.rows()), kTruncated);
    GridField fast;
    kde.estimate(c.p, fast);
    const GridField direct = truncatedDirect(c.grid, c.h, c.p);
    const double error = relativeError(fast, direct);
    std::printf("[ info     ] truncated vs its sum term by term, %s: %.2e\n", c.name, error);
    EXPECT_LT(error, 1e-12) << c.name;
  }
}

// Issue 17: a kernel far wider than the arena overflowed the window's cell count (int), and the
// estimate failed with "binned estimate on an estimator whose scratch was not built for it".
TEST(KdeTest, AnyBandwidthKeepsTheEstimatorConsistent) {
  const Grid g{64, 64, 1.0, 1.0};
  for (const double h : {1e7, 1e300}) {
    KernelDensityEstimator kde(g, h, 64);
    GridField density;
    EXPECT_NO_THROW(kde.estimate(uniformSamples(g, 64, 3), density)) << h;
    EXPECT_TRUE(density.allFinite()) << h;
  }
}

TEST(KdeTest, ExactMatchesTheClosedFormForOneSampleFarFromTheWalls) {
  // Independent reference: a lone sample at the centre, images negligible (> 11 h away).
  const Grid g{64, 64, 1.0, 1.0};
  const double h = 0.045;
  PointArray p(1, 2);
  p << 0.5, 0.5;
  GridField exact;
  estimateDensityExact(g, h, p, exact);
  for (int iy = 20; iy < 44; iy += 3)
    for (int ix = 20; ix < 44; ix += 5) {
      const double r2 = std::pow(g.cellCenterX(ix) - 0.5, 2) + std::pow(g.cellCenterY(iy) - 0.5, 2);
      EXPECT_NEAR(exact(iy, ix), std::exp(-r2 / (2 * h * h)) / (2 * kPi * h * h), 1e-9);
    }
}

// Mass of the truncated estimate: each 1-D kernel loses 2 Phi(-6) = 2.0e-9 beyond 6 h, so the mass
// is 1 - 3.9e-9 (measured: -3.96e-9 uniform, -3.79e-9 at the walls); the midpoint rule over the
// cells is exact to far below that for a reflected Gaussian with h / dx = 2.9. 1e-7 leaves 25x
// margin. Without the mirror images a robot at a wall loses up to half its mass: seen as mass 0.917
// (uniform) and 0.522 (the wall set below, every robot within 0.22 h of a wall).
constexpr double kTruncatedMassTolerance = 1e-7;

TEST(KdeTest, MassIsOneForUniformSamples) {
  const Grid g{64, 48, 1.0, 0.75};
  KernelDensityEstimator kde(g, 0.045, 2000, kTruncated);
  GridField d;
  kde.estimate(uniformSamples(g, 2000, 7), d);
  EXPECT_EQ(kde.lastMethod(), KdeMethod::Truncated);
  EXPECT_NEAR(integrate(g, d), 1.0, kTruncatedMassTolerance);
}

TEST(KdeTest, MassIsOneForSamplesAtTheWalls) {
  const Grid g{64, 48, 1.0, 0.75};
  KernelDensityEstimator kde(g, 0.045, 2000, kTruncated);
  GridField d;
  kde.estimate(nearWallSamples(g, 2000, 8), d);
  EXPECT_EQ(kde.lastMethod(), KdeMethod::Truncated);
  EXPECT_NEAR(integrate(g, d), 1.0, kTruncatedMassTolerance);
}

TEST(KdeTest, WithoutReflectionASampleAtAWallWouldLoseHalfItsMass) {
  const Grid g{64, 64, 1.0, 1.0};
  const double h = 0.045;
  for (const auto& [x, y, unreflected_mass] :
       {std::tuple{0.0, 0.5, 0.5}, std::tuple{0.0, 0.0, 0.25}, std::tuple{0.5, 0.5, 1.0}}) {
    PointArray p(1, 2);
    p << x, y;
    GridField exact;
    estimateDensityExact(g, h, p, exact);
    EXPECT_NEAR(integrate(g, exact), 1.0, 1e-9) << "sample at " << x << ", " << y;
    // Independent: the same kernel with no images.
    double plain = 0.0;
    for (int iy = 0; iy < g.ny; ++iy)
      for (int ix = 0; ix < g.nx; ++ix) {
        const double r2 = std::pow(g.cellCenterX(ix) - x, 2) + std::pow(g.cellCenterY(iy) - y, 2);
        plain += std::exp(-r2 / (2 * h * h)) / (2 * kPi * h * h) * g.cellArea();
      }
    EXPECT_NEAR(plain, unreflected_mass, 1e-6);
  }
}

TEST(KdeTest, IdenticalPositionsStayFiniteAndPositive) {
  const Grid g{64, 64, 1.0, 1.0};
  PointArray p = PointArray::Constant(500, 2, 0.3);
  KernelDensityEstimator kde(g, 0.01, 500, kTruncated);
  GridField d;
  kde.estimate(p, d);
  EXPECT_TRUE(d.allFinite());
  EXPECT_GT(d.minCoeff(), 0.0);
  EXPECT_NEAR(integrate(g, d), 1.0, 1e-3);
}

TEST(KdeTest, AllInOneCornerStaysFiniteAndPositive) {
  const Grid g{64, 64, 1.0, 1.0};
  PointArray p = PointArray::Zero(300, 2);
  GridField fast, exact;
  KernelDensityEstimator kde(g, 0.01, 300, kTruncated);
  kde.estimate(p, fast);
  estimateDensityExact(g, 0.01, p, exact);
  for (const GridField* d : {&fast, &exact}) {
    EXPECT_TRUE(d->allFinite());
    EXPECT_GE(d->minCoeff(), 1e-12 / (g.width_m * g.height_m));  // the documented floor
  }
  EXPECT_LT(relativeError(fast, exact), kKdeRelativeErrorBound);
}

TEST(KdeTest, ActiveMaskExcludesRobots) {
  const Grid g{32, 40, 1.0, 1.25};
  const PointArray all = uniformSamples(g, 100, 9);
  std::vector<unsigned char> active(100, 0);
  PointArray subset(0, 2);
  for (int i = 0; i < 100; i += 3) {
    active[static_cast<std::size_t>(i)] = 1;
    subset.conservativeResize(subset.rows() + 1, 2);
    subset.row(subset.rows() - 1) = all.row(i);
  }
  KernelDensityEstimator kde(g, 0.05, 100, kTruncated);
  GridField masked, reference;
  kde.estimate(all, masked, &active);
  kde.estimate(subset, reference);
  EXPECT_LT(relativeError(masked, reference), 1e-14);  // N counts active robots only
  GridField unmasked;
  kde.estimate(all, unmasked);
  EXPECT_GT(relativeError(unmasked, reference), 1e-3);  // the mask did something
}

TEST(KdeTest, NoActiveRobotsGivesTheUniformDensity) {
  const Grid g{16, 8, 2.0, 1.0};
  KernelDensityEstimator kde(g, 0.1, 10, kTruncated);
  GridField d;
  const std::vector<unsigned char> none(10, 0);
  kde.estimate(uniformSamples(g, 10, 10), d, &none);
  EXPECT_EQ(d.minCoeff(), 0.5);
  EXPECT_EQ(d.maxCoeff(), 0.5);
  kde.estimate(PointArray(0, 2), d);
  EXPECT_EQ(d.maxCoeff(), 0.5);
}

TEST(KdeTest, EstimateAllocatesNothingAfterTheFirstCall) {
  const Grid g{64, 64, 1.0, 1.0};
  const PointArray p = uniformSamples(g, 1024, 11);
  const std::vector<unsigned char> active(1024, 1);
  KernelDensityEstimator kde(g, 0.045, 1024, kTruncated);
  GridField d;
  kde.estimate(p, d);
  const double* buffer = d.data();
  EXPECT_EQ(test::countAllocations([&] {
              kde.estimate(p, d);
              kde.estimate(p, d, &active);
            }),
            0u);
  EXPECT_EQ(d.data(), buffer);
}

TEST(KdeTest, RejectsBadInput) {
  const Grid g{16, 16, 1.0, 1.0};
  EXPECT_THROW(KernelDensityEstimator(g, 0.0, 10), InputError);
  EXPECT_THROW(KernelDensityEstimator(g, NAN, 10), InputError);
  EXPECT_THROW(KernelDensityEstimator(Grid{1, 16, 1.0, 1.0}, 0.1, 10), InputError);
  KernelDensityEstimator kde(g, 0.1, 10, kTruncated);
  GridField d;
  try {
    kde.estimate(uniformSamples(g, 11, 12), d);
    ADD_FAILURE() << "11 robots accepted by an estimator built for 10";
  } catch (const ContractError& e) {
    EXPECT_NE(std::string(e.what()).find("built for 10"), std::string::npos) << e.what();
  }
  const std::vector<unsigned char> short_mask(3, 1);
  EXPECT_THROW(kde.estimate(uniformSamples(g, 5, 13), d, &short_mask), ContractError);
  PointArray bad = uniformSamples(g, 5, 14);
  bad(2, 1) = NAN;
  EXPECT_THROW(kde.estimate(bad, d), ContractError);
  EXPECT_THROW(estimateDensityExact(g, 0.1, bad, d), ContractError);
}

TEST(KdeTest, RobotsSlightlyOutsideCountAtTheWall) {
  const Grid g{32, 32, 1.0, 1.0};
  PointArray outside(2, 2), at_wall(2, 2);
  outside << -0.001, 0.5, 0.4, 1.002;
  at_wall << 0.0, 0.5, 0.4, 1.0;
  KernelDensityEstimator kde(g, 0.05, 2, kTruncated);
  GridField a, b;
  kde.estimate(outside, a);
  kde.estimate(at_wall, b);
  EXPECT_EQ(a, b);
}

// The paper's setup; reports the time per estimate (Release builds: well under 1 ms).
TEST(KdeTest, PaperSetupAccuracyAndTiming) {
  const Grid g{64, 64, 1.0, 1.0};
  const PointArray p = uniformSamples(g, 1024, 15);
  KernelDensityEstimator kde(g, 0.045, 1024, kTruncated);
  GridField fast, exact;
  kde.estimate(p, fast);
  constexpr int kRepeats = 200;
  const auto start = std::chrono::steady_clock::now();
  for (int r = 0; r < kRepeats; ++r) kde.estimate(p, fast);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count() /
      kRepeats;
  estimateDensityExact(g, 0.045, p, exact);
  const double error = relativeError(fast, exact);
  std::printf("[ info     ] fast KDE N=1024 64x64 h=0.045: %.3f ms/estimate, rel. error %.2e\n", ms,
              error);
  RecordProperty("fast_kde_ms", std::to_string(ms));
  EXPECT_LT(error, kKdeRelativeErrorBound);
}


// --- binned estimate, automatic choice, threads (docs/performance.md) ---

KdeOptions binnedOptions(int refinement = 4) {
  KdeOptions o;
  o.method = KdeMethod::Binned;
  o.bin_refinement = refinement;
  return o;
}

double binnedError(const Grid& g, double h, const PointArray& p, int refinement, double* bound,
                   const GridField* exact_in = nullptr) {
  KernelDensityEstimator kde(g, h, static_cast<int>(p.rows()), binnedOptions(refinement));
  GridField fast, exact;
  kde.estimate(p, fast);
  EXPECT_EQ(kde.lastMethod(), KdeMethod::Binned);
  if (exact_in != nullptr)
    exact = *exact_in;
  else
    estimateDensityExact(g, h, p, exact);
  *bound = kde.binnedRelativeErrorBound();
  return relativeError(fast, exact);
}

TEST(KdeBinned, MatchesExactWithinItsDocumentedBound) {
  const Grid g{64, 64, 1.0, 1.0};
  const Grid wide{48, 24, 2.0, 1.0};
  const SampleCase cases[] = {{"uniform", g, 0.045, uniformSamples(g, 600, 21)},
                        {"clustered", g, 0.045, clusteredSamples(g, 600, 22)},
                        {"clustered h=0.02", g, 0.02, clusteredSamples(g, 600, 23)},
                        {"near walls 2x1", wide, 0.045, nearWallSamples(wide, 600, 24)}};
  for (const SampleCase& c : cases) {
    GridField exact;
    estimateDensityExact(c.grid, c.h, c.p, exact);
    for (const int m : {1, 2, 4, 8}) {
      double bound = 0.0;
      const double error = binnedError(c.grid, c.h, c.p, m, &bound, &exact);
      std::printf("[ info     ] binned %-18s m=%d: rel. error %.2e, bound %.2e\n", c.name, m, error,
                  bound);
      EXPECT_LT(error, bound) << c.name << " m=" << m;
    }
  }
}

TEST(KdeBinned, PaperGridBoundIsSmallAndOneClusterComesClose) {
  // All robots at one point half-way between two bin nodes: the worst case of the interpolation.
  const Grid g{64, 64, 1.0, 1.0};
  KernelDensityEstimator kde(g, 0.045, 100, binnedOptions(4));
  EXPECT_LT(kde.binnedRelativeErrorBound(), 7e-3);
  EXPECT_GT(kde.binnedRelativeErrorBound(), 1e-3);
  const double delta = 1.0 / 256.0;
  const PointArray p = PointArray::Constant(100, 2, 0.5 * delta + 0.5 + 0.5 / 64);
  // (one exact evaluation of 100 coincident robots is cheap)
  double bound = 0.0;
  const double error = binnedError(g, 0.045, p, 4, &bound);
  EXPECT_LT(error, bound);
  EXPECT_GT(error, 0.05 * bound);  // the bound is not absurdly loose
}

TEST(KdeBinned, MassIsOneAndActiveMaskAndEmptyWork) {
  const Grid g{64, 64, 1.0, 1.0};
  const PointArray p = nearWallSamples(g, 3000, 25);
  KernelDensityEstimator kde(g, 0.045, 3000, binnedOptions());
  GridField d;
  kde.estimate(p, d);
  EXPECT_NEAR(integrate(g, d), 1.0, 2e-3);
  EXPECT_GT(d.minCoeff(), 0.0);
  // The mask: the first half only equals the estimate of the first half.
  std::vector<unsigned char> active(3000, 0);
  for (int i = 0; i < 1500; ++i) active[static_cast<std::size_t>(i)] = 1;
  GridField masked, half;
  kde.estimate(p, masked, &active);
  kde.estimate(p.topRows(1500).eval(), half);
  EXPECT_LT(relativeError(masked, half), 1e-14);
  std::fill(active.begin(), active.end(), 0);
  kde.estimate(p, masked, &active);
  EXPECT_EQ(masked.maxCoeff(), 1.0);
  EXPECT_EQ(masked.minCoeff(), 1.0);
  PointArray bad = p;
  bad(2000, 0) = NAN;
  EXPECT_THROW(kde.estimate(bad, d), ContractError);
}

TEST(KdeBinned, EstimateAllocatesNothingAfterTheFirstCall) {
  const Grid g{64, 64, 1.0, 1.0};
  const PointArray p = uniformSamples(g, 70000, 26);  // several binning chunks
  KernelDensityEstimator kde(g, 0.045, 70000, binnedOptions());
  GridField d;
  kde.estimate(p, d);
  EXPECT_EQ(test::countAllocations([&] { kde.estimate(p, d); }), 0u);
}

// Coarsening another estimator's linear bins is linear binning at the coarse nodes: the estimate
// from the bins is the estimate of the robots, at any bandwidth, up to rounding.
TEST(KdeBinned, FromTheBinsOfAFinerEstimatorIsTheEstimateOfTheRobots) {
  const Grid g{48, 32, 1.5, 1.0};
  const PointArray p = clusteredSamples(g, 40000, 28);  // several binning chunks in the source
  KernelDensityEstimator source(g, 0.03, 40000, binnedOptions(4));
  GridField d;
  source.estimate(p, d);
  for (const int m : {1, 2, 4}) {
    KernelDensityEstimator reference(g, 0.08, 40000, binnedOptions(m));
    ASSERT_TRUE(reference.canEstimateFromBinsOf(source)) << m;
    GridField direct, reused;
    reference.estimate(p, direct);
    reference.estimateFromBinsOf(source, reused);
    EXPECT_LT(relativeError(reused, direct), 1e-13) << "refinement " << m;
    EXPECT_EQ(reference.lastCounted(), 40000);
    EXPECT_EQ(test::countAllocations([&] { reference.estimateFromBinsOf(source, reused); }), 0u);
  }
  // The robots an active mask left out are left out of the bins too.
  std::vector<unsigned char> active(40000, 1);
  for (int i = 0; i < 40000; i += 3) active[static_cast<std::size_t>(i)] = 0;
  source.estimate(p, d, &active);
  KernelDensityEstimator reference(g, 0.08, 40000, binnedOptions(2));
  PointArray kept(0, 2);
  for (int i = 0; i < 40000; ++i)
    if (active[static_cast<std::size_t>(i)] != 0) kept.conservativeResize(kept.rows() + 1, 2), kept.row(kept.rows() - 1) = p.row(i);
  GridField direct, reused;
  reference.estimate(kept, direct);
  reference.estimateFromBinsOf(source, reused);
  EXPECT_LT(relativeError(reused, direct), 1e-13);
}

TEST(KdeBinned, FromBinsOnlyWhereTheyAreThoseOfTheLastBinnedEstimate) {
  const Grid g{48, 32, 1.5, 1.0};
  const PointArray p = uniformSamples(g, 5000, 29);
  KernelDensityEstimator source(g, 0.03, 5000, binnedOptions(4));
  KernelDensityEstimator reference(g, 0.08, 5000, binnedOptions(2));
  GridField d;
  EXPECT_FALSE(reference.canEstimateFromBinsOf(source)) << "no estimate yet";
  source.estimate(p, d);
  EXPECT_TRUE(reference.canEstimateFromBinsOf(source));
  EXPECT_FALSE(reference.canEstimateFromBinsOf(reference)) << "its own bins";
  KernelDensityEstimator thirds(g, 0.08, 5000, binnedOptions(3));
  EXPECT_FALSE(thirds.canEstimateFromBinsOf(source)) << "4 nodes per cell do not coarsen to 3";
  KernelDensityEstimator other_grid(Grid{48, 32, 1.5, 1.2}, 0.08, 5000, binnedOptions(2));
  EXPECT_FALSE(other_grid.canEstimateFromBinsOf(source));
  KernelDensityEstimator truncated_reference(g, 0.08, 5000, kTruncated);
  EXPECT_FALSE(truncated_reference.canEstimateFromBinsOf(source)) << "it would not bin";
  EXPECT_THROW(truncated_reference.estimateFromBinsOf(source, d), ContractError);
  KernelDensityEstimator truncated_source(g, 0.03, 5000, kTruncated);
  truncated_source.estimate(p, d);
  EXPECT_FALSE(reference.canEstimateFromBinsOf(truncated_source)) << "its last estimate did not bin";
}

TEST(KdeAuto, TruncatedForThePaperSetupBinnedForLargeN) {
  const Grid g{64, 64, 1.0, 1.0};
  KernelDensityEstimator kde(g, 0.045, 1000000);
  EXPECT_EQ(kde.methodFor(1024), KdeMethod::Truncated);
  EXPECT_EQ(kde.methodFor(10000), KdeMethod::Binned);
  EXPECT_EQ(kde.methodFor(1000000), KdeMethod::Binned);
  EXPECT_LE(kde.binnedRelativeErrorBound(), kKdeAutoBinnedMaxError);
  // The paper setup still gives the truncated result (pinned hashes downstream depend on it).
  const PointArray p = uniformSamples(g, 1024, 27);
  KernelDensityEstimator forced(g, 0.045, 1024, KdeOptions{KdeMethod::Truncated, 4});
  GridField a, b;
  kde.estimate(p, a);
  forced.estimate(p, b);
  EXPECT_EQ(kde.lastMethod(), KdeMethod::Truncated);
  EXPECT_EQ(a, b);
  // A bandwidth so small against the cells that binning would be too coarse: never binned.
  KernelDensityEstimator sharp(g, 0.004, 1000000);
  EXPECT_GT(sharp.binnedRelativeErrorBound(), kKdeAutoBinnedMaxError);
  EXPECT_EQ(sharp.methodFor(1000000), KdeMethod::Truncated);
}

TEST(KdeAuto, LargeNStaysWithinTheBinnedBoundOfExact) {
  // Small grid so that the exact estimate of 20,000 robots stays quick.
  const Grid g{16, 16, 1.0, 1.0};
  const PointArray p = clusteredSamples(g, 20000, 28);
  KernelDensityEstimator kde(g, 0.1, 20000);
  GridField fast, exact;
  kde.estimate(p, fast);
  estimateDensityExact(g, 0.1, p, exact);
  const double bound = kde.lastMethod() == KdeMethod::Binned ? kde.binnedRelativeErrorBound()
                                                             : kKdeRelativeErrorBound;
  EXPECT_LT(relativeError(fast, exact), bound);
}

TEST(KdeThreads, ChunkedTruncatedMatchesExact) {
  const Grid g{16, 16, 1.0, 1.0};
  const PointArray p = uniformSamples(g, 20000, 29);  // 5 chunks
  KernelDensityEstimator kde(g, 0.1, 20000, KdeOptions{KdeMethod::Truncated, 4});
  GridField fast, exact;
  kde.estimate(p, fast);
  estimateDensityExact(g, 0.1, p, exact);
  EXPECT_LT(relativeError(fast, exact), kKdeRelativeErrorBound);
}

TEST(KdeThreads, IdenticalResultsForOneTwoAndThreeThreads) {
  test::ThreadCountGuard guard;
  const Grid g{64, 64, 1.0, 1.0};
  const PointArray p = clusteredSamples(g, 300000, 30);
  std::vector<unsigned char> active(300000, 1);
  for (std::size_t i = 0; i < active.size(); i += 7) active[i] = 0;
  KernelDensityEstimator truncated(g, 0.045, 300000, KdeOptions{KdeMethod::Truncated, 4});
  KernelDensityEstimator binned(g, 0.045, 300000, binnedOptions());
  GridField ref_t, ref_b, ref_m, d;
  const PointArray p_t = p.topRows(30000).eval();  // 8 truncated chunks
  for (const int threads : {1, 2, 3}) {
    guard.set(threads);
    if (threads == 1) {
      truncated.estimate(p_t, ref_t);
      binned.estimate(p, ref_b);
      binned.estimate(p, ref_m, &active);
      continue;
    }
    truncated.estimate(p_t, d);
    EXPECT_EQ(d, ref_t) << threads << " threads";
    binned.estimate(p, d);
    EXPECT_EQ(d, ref_b) << threads << " threads";
    binned.estimate(p, d, &active);
    EXPECT_EQ(d, ref_m) << threads << " threads";
  }
}

}  // namespace
}  // namespace swarm::control

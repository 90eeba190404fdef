// The sliced Wasserstein distance against closed forms and an independent brute-force reference.
#include <swarm/common/parallel.hpp>
#include <swarm/common/rng.hpp>
#include <swarm/control/sliced_wasserstein.hpp>
#include <swarm/control/target_region.hpp>

#include <gtest/gtest.h>

#include "../common/thread_count_guard.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <vector>

#include "alloc_counter.hpp"

namespace swarm::control {
namespace {

// Cell averages of an isotropic Gaussian (exact, by erf), so the grid density is the Gaussian's own
// piecewise-constant projection.
GridField gaussianCells(const Grid& grid, double mx, double my, double s) {
  GridField p(grid.ny, grid.nx);
  const auto mass1d = [s](double a, double b, double m) {
    return 0.5 * (std::erf((b - m) / (s * std::sqrt(2.0))) - std::erf((a - m) / (s * std::sqrt(2.0))));
  };
  for (int iy = 0; iy < grid.ny; ++iy)
    for (int ix = 0; ix < grid.nx; ++ix)
      p(iy, ix) = mass1d(ix * grid.dx(), (ix + 1) * grid.dx(), mx) * mass1d(iy * grid.dy(), (iy + 1) * grid.dy(), my) /
                  grid.cellArea();
  return p;
}

PointArray gaussianPoints(int n, double mx, double my, double s, std::uint64_t seed) {
  Rng rng(seed);
  PointArray x(n, 2);
  for (int i = 0; i < n; ++i) {
    x(i, 0) = mx + s * rng.normal();
    x(i, 1) = my + s * rng.normal();
  }
  return x;
}

// Points drawn from the grid density itself: a cell by its mass, then uniform inside it.
PointArray samplesOf(const Grid& grid, const GridField& p, int n, std::uint64_t seed) {
  Rng rng(seed);
  std::vector<double> cdf(static_cast<std::size_t>(p.size()));
  std::partial_sum(p.data(), p.data() + p.size(), cdf.begin());
  PointArray x(n, 2);
  for (int i = 0; i < n; ++i) {
    const auto cell = std::min<std::ptrdiff_t>(std::upper_bound(cdf.begin(), cdf.end(), rng.uniform() * cdf.back()) - cdf.begin(),
                                               static_cast<std::ptrdiff_t>(cdf.size()) - 1);
    x(i, 0) = (static_cast<double>(cell % grid.nx) + rng.uniform()) * grid.dx();
    x(i, 1) = (static_cast<double>(cell / grid.nx) + rng.uniform()) * grid.dy();
  }
  return x;
}

GridField twoBlobs(const Grid& grid) {
  GridField p(grid.ny, grid.nx);
  for (int iy = 0; iy < grid.ny; ++iy)
    for (int ix = 0; ix < grid.nx; ++ix) {
      const double x = grid.cellCenterX(ix), y = grid.cellCenterY(iy);
      p(iy, ix) = std::exp(-((x - 0.3) * (x - 0.3) + (y - 0.3) * (y - 0.3)) / 0.02) +
                  std::exp(-((x - 0.7) * (x - 0.7) + (y - 0.7) * (y - 0.7)) / 0.02) + 0.01;
    }
  return p / (p.sum() * grid.cellArea());
}

// The reference: for each direction, the exact empirical quantiles of the points (sorted) against
// the target's projection represented by 24 x 24 sub-points per cell, transported by the sorted
// merge of two discrete measures. Independent of the binned implementation.
double bruteForceSliced(const Grid& grid, const GridField& p, const PointArray& x, int directions) {
  constexpr int kSub = 24;
  double sum = 0.0;
  const double mass = p.sum();
  for (int k = 0; k < directions; ++k) {
    const double th = (k + 0.5) * std::numbers::pi / directions, c = std::cos(th), s = std::sin(th);
    std::vector<double> a(static_cast<std::size_t>(x.rows()));
    for (Eigen::Index i = 0; i < x.rows(); ++i) a[static_cast<std::size_t>(i)] = x(i, 0) * c + x(i, 1) * s;
    std::sort(a.begin(), a.end());
    std::vector<std::pair<double, double>> b;  // (position, weight)
    for (int iy = 0; iy < grid.ny; ++iy)
      for (int ix = 0; ix < grid.nx; ++ix)
        for (int u = 0; u < kSub; ++u)
          for (int v = 0; v < kSub; ++v)
            b.emplace_back(((ix + (u + 0.5) / kSub) * grid.dx()) * c + ((iy + (v + 0.5) / kSub) * grid.dy()) * s,
                           p(iy, ix) / mass / (kSub * kSub));
    std::sort(b.begin(), b.end());
    // Merge the two quantile functions (both step functions of q).
    double q = 0.0, w2 = 0.0;
    std::size_t ia = 0, ib = 0;
    double qa = 1.0 / static_cast<double>(a.size()), qb = b[0].second;
    while (ia < a.size() && ib < b.size()) {
      const double next = std::min(qa, qb);
      w2 += (next - q) * (a[ia] - b[ib].first) * (a[ia] - b[ib].first);
      q = next;
      if (qa <= q + 1e-15) qa = static_cast<double>(++ia + 1) / static_cast<double>(a.size());
      if (qb <= q + 1e-15 && ++ib < b.size()) qb += b[ib].second;
    }
    sum += w2;
  }
  return std::sqrt(sum / directions);
}

TEST(SlicedWasserstein, OneDimensionalTransportOfAShiftIsTheShift) {
  // Uniform on bins [2, 12) against uniform on [5, 15): every quantile moves by 3 bins.
  constexpr int kBins = 20;
  std::vector<double> a(kBins + 1), b(kBins + 1);
  for (int i = 0; i <= kBins; ++i) {
    a[static_cast<std::size_t>(i)] = std::clamp((i - 2) / 10.0, 0.0, 1.0);
    b[static_cast<std::size_t>(i)] = std::clamp((i - 5) / 10.0, 0.0, 1.0);
  }
  EXPECT_NEAR(SlicedWasserstein::transport1d(a.data(), b.data(), kBins, 0.25), 0.75, 1e-12);
  EXPECT_NEAR(SlicedWasserstein::transport1d(a.data(), a.data(), kBins, 0.25), 0.0, 1e-12);
  // Uniform [0, 1) against a point mass spread over the bin [0, 0.1): E (U - V)^2 with V uniform on
  // [0, 0.1) coupled monotonically, (q - 0.1 q)^2 integrated = 0.81 / 3.
  std::vector<double> u(11), v(11, 1.0);
  for (int i = 0; i <= 10; ++i) u[static_cast<std::size_t>(i)] = i / 10.0;
  v[0] = 0.0;
  EXPECT_NEAR(SlicedWasserstein::transport1d(u.data(), v.data(), 10, 0.1), std::sqrt(0.81 / 3.0), 1e-12);
}

TEST(SlicedWasserstein, TwoGaussiansHaveTheClosedForm) {
  // Isotropic Gaussians N(m1, s1^2 I) and N(m2, s2^2 I): each projection is 1-D Gaussian, W2^2 =
  // (u . dm)^2 + (s1 - s2)^2, and the mean over evenly spaced directions of (u . dm)^2 is |dm|^2 / 2.
  const Grid grid{240, 240, 12.0, 12.0};
  const double s1 = 0.5, s2 = 0.8;
  const PointArray x = gaussianPoints(200000, 5.0, 6.0, s1, 11);
  const PointArray same = gaussianPoints(200000, 7.0, 6.5, s2, 12);
  for (const SlicedMethod method : {SlicedMethod::Points, SlicedMethod::Cells}) {
    SlicedWasserstein sw(grid, 200000, {16, 4, method});
    sw.setTarget(gaussianCells(grid, 7.0, 6.5, s2));
    const double expected = std::sqrt((4.0 + 0.25) / 2.0 + (s1 - s2) * (s1 - s2));
    EXPECT_NEAR(sw.distance(x), expected, 0.005 * expected);
    EXPECT_EQ(sw.lastMethod(), method);
    // Direction by direction too.
    for (int k = 0; k < sw.directions(); ++k) {
      const double th = sw.directionAngle(k);
      const double shift = 2.0 * std::cos(th) + 0.5 * std::sin(th);
      EXPECT_NEAR(sw.directionalDistance(k), std::sqrt(shift * shift + (s1 - s2) * (s1 - s2)), 0.01) << k;
    }
    // Same Gaussian: only the sampling noise and the bins remain.
    EXPECT_LT(sw.distance(same), 0.01);
  }
}

TEST(SlicedWasserstein, ATranslationIsTheTrueW2OverRootTwo) {
  // The target is uniform on the left quarter; the points fill the right quarter evenly: a pure
  // translation by 0.75 m, W2 = 0.75 and SW2 = 0.75 / sqrt 2.
  const Grid grid{64, 64, 1.0, 1.0};
  GridField p = GridField::Zero(64, 64);
  p.leftCols(16).setConstant(4.0);
  PointArray x(64 * 256, 2);
  for (int i = 0; i < 64 * 4; ++i)
    for (int j = 0; j < 64; ++j) {
      x(i * 64 + j, 0) = 0.75 + (i + 0.5) / (64.0 * 4.0) * 0.25;
      x(i * 64 + j, 1) = (j + 0.5) / 64.0;
    }
  for (const SlicedMethod method : {SlicedMethod::Points, SlicedMethod::Cells}) {
    SlicedWasserstein sw(grid, static_cast<int>(x.rows()), {16, 4, method});
    sw.setTarget(p);
    EXPECT_NEAR(sw.distance(x), 0.75 / std::sqrt(2.0), 2e-3);
  }
}

TEST(SlicedWasserstein, SamplesOfTheTargetTendToZeroAsNGrows) {
  const Grid grid{64, 64, 1.0, 1.0};
  const GridField p = twoBlobs(grid);
  SlicedWasserstein sw(grid, 1 << 20);
  sw.setTarget(p);
  std::vector<double> mean;
  for (const int n : {1000, 10000, 100000, 1000000}) {
    double sum = 0.0;
    for (std::uint64_t seed = 1; seed <= 3; ++seed) sum += sw.distance(samplesOf(grid, p, n, seed));
    mean.push_back(sum / 3.0);
  }
  // Monte Carlo: ~ N^(-1/2), a factor ~3.2 per decade; the bins add nothing for the target's own
  // samples, nor do the sub-cells (uniform within a cell, as the target is) that N = 10^6 is counted in.
  EXPECT_EQ(sw.lastMethod(), SlicedMethod::Cells);
  for (std::size_t i = 1; i < mean.size(); ++i) EXPECT_LT(mean[i], mean[i - 1] / 2.2) << i;
  EXPECT_LT(mean.back(), 1e-3);
}

TEST(SlicedWasserstein, AgreesWithTheBruteForceReference) {
  const Grid grid{32, 32, 1.0, 1.0};
  const GridField p = twoBlobs(grid);
  SlicedWasserstein sw(grid, 3000, {8, 4});
  sw.setTarget(p);
  for (std::uint64_t seed : {3u, 4u}) {
    Rng rng(seed);
    PointArray x(3000, 2);  // a uniform swarm: far from the target
    for (Eigen::Index i = 0; i < x.rows(); ++i) x(i, 0) = rng.uniform(), x(i, 1) = rng.uniform();
    const double reference = bruteForceSliced(grid, p, x, 8);
    // The bins spread each point over one bin width (1/128 m): the distance moves by less than that.
    EXPECT_NEAR(sw.distance(x), reference, sw.binWidth()) << seed;
    const PointArray near = samplesOf(grid, p, 3000, seed);
    EXPECT_NEAR(sw.distance(near), bruteForceSliced(grid, p, near, 8), sw.binWidth()) << seed;
  }
}

// The sub-cells against the exact sort, and against each point counted in its bin: within the
// bound the method states (and, in practice, far within it).
TEST(SlicedWasserstein, CellsStayWithinTheirBoundOfPointsAndOfTheExactSort) {
  const Grid square{32, 32, 1.0, 1.0};
  const Grid wide{48, 20, 2.0, 1.0};  // non-square cells: a_x != a_y
  for (const Grid& grid : {square, wide}) {
    const GridField p = twoBlobs(grid);
    SlicedWasserstein points(grid, 20000, {8, 4, SlicedMethod::Points});
    SlicedWasserstein cells(grid, 20000, {8, 4, SlicedMethod::Cells});
    points.setTarget(p);
    cells.setTarget(p);
    const double bound = cells.cellsBound_m();
    EXPECT_GT(bound, 2.4 * cells.binWidth());
    EXPECT_LT(bound, 3.2 * cells.binWidth());
    Rng rng(5);
    PointArray uniform(20000, 2);
    for (Eigen::Index i = 0; i < uniform.rows(); ++i)
      uniform(i, 0) = grid.width_m * rng.uniform(), uniform(i, 1) = grid.height_m * rng.uniform();
    for (const PointArray& x : {uniform, samplesOf(grid, p, 20000, 6), gaussianPoints(20000, 0.1, 0.9, 0.05, 7)}) {
      const double by_points = points.distance(x), by_cells = cells.distance(x);
      EXPECT_LT(std::abs(by_cells - by_points), bound);
      EXPECT_LT(std::abs(by_cells - by_points), 0.05 * cells.binWidth()) << "in practice far within";
      EXPECT_NEAR(by_cells, bruteForceSliced(grid, p, x, 8), bound + cells.binWidth());  // (a second each)
      for (int k = 0; k < 8; ++k)
        EXPECT_LT(std::abs(cells.directionalDistance(k) - points.directionalDistance(k)), bound) << k;
    }
  }
}

// Points evenly on a lattice four per sub-cell and axis fill the arena uniformly: both methods put them
// at ~0 from the uniform target (what is left is the rounding of the sub-cells to the fine nodes).
TEST(SlicedWasserstein, AnEvenLatticeIsAtZeroFromTheUniformTargetByBothMethods) {
  const Grid grid{32, 32, 1.0, 1.0};
  constexpr int kSide = 32 * 4 * 4;
  PointArray x(kSide * kSide, 2);
  for (int i = 0; i < kSide; ++i)
    for (int j = 0; j < kSide; ++j) x(i * kSide + j, 0) = (j + 0.5) / kSide, x(i * kSide + j, 1) = (i + 0.5) / kSide;
  for (const SlicedMethod method : {SlicedMethod::Points, SlicedMethod::Cells}) {
    SlicedWasserstein sw(grid, kSide * kSide, {16, 4, method});
    sw.setTarget(GridField::Constant(32, 32, 1.0));
    EXPECT_LT(sw.distance(x), 0.01 * sw.binWidth()) << (method == SlicedMethod::Cells ? "cells" : "points");
  }
}

TEST(SlicedWasserstein, AutoCountsInSubcellsFromTwoPointsPerSubcell) {
  const Grid grid{64, 64, 1.0, 1.0};  // 256 x 256 sub-cells
  SlicedWasserstein sw(grid, 1 << 20);
  EXPECT_EQ(sw.methodFor(1024), SlicedMethod::Points);
  EXPECT_EQ(sw.methodFor(131071), SlicedMethod::Points);
  EXPECT_EQ(sw.methodFor(131072), SlicedMethod::Cells);
  EXPECT_EQ(SlicedWasserstein(grid, 100, {16, 4, SlicedMethod::Cells}).methodFor(10), SlicedMethod::Cells);
}

// The directions of K = 16 are every third of K = 48 (th = (k + 1/2) pi / K), computed there beside
// other directions (16 at a time): each direction's distance is its own.
TEST(SlicedWasserstein, ADirectionsDistanceDoesNotDependOnTheDirectionsBesideIt) {
  const Grid grid{64, 64, 1.0, 1.0};
  const GridField p = twoBlobs(grid);
  const PointArray x = gaussianPoints(5000, 0.4, 0.6, 0.1, 9);
  for (const SlicedMethod method : {SlicedMethod::Points, SlicedMethod::Cells}) {
    SlicedWasserstein few(grid, 5000, {16, 4, method}), many(grid, 5000, {48, 4, method});
    few.setTarget(p);
    many.setTarget(p);
    few.distance(x);
    many.distance(x);
    for (int k = 0; k < 16; ++k) {
      ASSERT_NEAR(many.directionAngle(3 * k + 1), few.directionAngle(k), 1e-15);
      EXPECT_NEAR(many.directionalDistance(3 * k + 1), few.directionalDistance(k), 1e-9 * few.directionalDistance(k)) << k;
    }
  }
}

TEST(SlicedWasserstein, SameForAnyThreadCountAndAllocatesNothing) {
  const Grid grid{64, 64, 1.0, 1.0};
  const GridField p = twoBlobs(grid);
  const PointArray x = samplesOf(grid, p, 300000, 5);
  SlicedWasserstein sw(grid, 300000);
  sw.setTarget(p);
  test::ThreadCountGuard threads;
  for (const Eigen::Index n : {Eigen::Index{300000}, Eigen::Index{100000}}) {  // Cells, Points
    const PointArray some = x.topRows(n);
    threads.set(1);
    const double one = sw.distance(some);
    threads.set(3);
    const double three = sw.distance(some);
    EXPECT_EQ(one, three) << n;
    EXPECT_EQ(test::countAllocations([&] {
                sw.setTarget(p);
                sw.distance(some);
              }),
              0u);
  }
}

TEST(SlicedWasserstein, RefusesABadTarget) {
  const Grid grid{8, 8, 1.0, 1.0};
  SlicedWasserstein sw(grid, 10);
  GridField p = GridField::Constant(8, 8, 1.0);
  p(2, 3) = -0.5;
  try {
    sw.setTarget(p);
    FAIL() << "a negative cell was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("row 2, column 3"), std::string::npos) << e.what();
  }
  EXPECT_THROW(sw.setTarget(GridField::Zero(8, 8)), InputError);
  EXPECT_THROW(SlicedWasserstein(grid, 10, {1, 4}), ContractError);
}

// --- the target's top-mass region --------------------------------------------------------------

TEST(TargetRegion, AFlatBarIsTakenWholeAndItsMassReported) {
  // A bar over a quarter of the arena holding 68% of the mass, the rest flat: the 50% region is the
  // whole bar (its cells tie), and it holds 68%, not 50%.
  const Grid grid{40, 40, 1.0, 1.0};
  GridField p(40, 40);
  p.setConstant(0.32 / 0.75);
  p.leftCols(10).setConstant(0.68 / 0.25);
  TargetRegion region(grid, 0.5, 1000);
  region.setTarget(p);
  EXPECT_NEAR(region.targetMass(), 0.68, 1e-12);
  EXPECT_NEAR(region.areaFraction(), 0.25, 1e-12);
  // 48 of 100 robots on the bar.
  PointArray x(100, 2);
  for (int i = 0; i < 100; ++i) x(i, 0) = i < 48 ? 0.1 : 0.6, x(i, 1) = 0.01 * i;
  EXPECT_DOUBLE_EQ(region.pointFraction(x), 0.48);
}

// Counted in sub-cells (a power of two per cell), the points are counted in the region's cells
// exactly: the fraction is the same number, points on and a rounding off cell edges and outside included.
TEST(TargetRegion, FromSubcellCountsIsThePointFraction) {
  const Grid grid{48, 20, 2.0, 1.0};
  const GridField p = twoBlobs(grid);
  Rng rng(8);
  PointArray x(100000, 2);
  for (Eigen::Index i = 0; i < x.rows(); ++i) {
    const int ix = static_cast<int>(rng.uniform() * grid.nx), iy = static_cast<int>(rng.uniform() * grid.ny);
    switch (i % 4) {
      case 0: x.row(i) << ix * grid.dx(), iy * grid.dy(); break;  // on a corner
      case 1: x.row(i) << std::nextafter(ix * grid.dx(), -1.0), std::nextafter((iy + 1) * grid.dy(), 0.0); break;
      case 2: x.row(i) << 2.2 * rng.uniform() - 0.1, 1.2 * rng.uniform() - 0.1; break;  // some outside
      default: x.row(i) << grid.width_m * rng.uniform(), grid.height_m * rng.uniform(); break;
    }
  }
  for (const int per_cell : {1, 2, 4, 8}) {
    SlicedWasserstein sw(grid, 100000, {8, per_cell, SlicedMethod::Cells});
    sw.setTarget(p);
    sw.distance(x);
    TargetRegion region(grid, 0.5, 100000);
    region.setTarget(p);
    EXPECT_EQ(region.fractionOfSubcellCounts(sw.subcellCounts(), per_cell, x.rows()), region.pointFraction(x)) << per_cell;
  }
}

TEST(TargetRegion, AgreesWithABruteForceThreshold) {
  const Grid grid{64, 64, 1.0, 1.0};
  const GridField p = twoBlobs(grid);
  TargetRegion region(grid, 0.5, 5000);
  region.setTarget(p);
  // Independent: the smallest threshold t (over the cell values) whose set still holds >= 50%.
  double best = 0.0;
  for (Eigen::Index k = 0; k < p.size(); ++k) {
    const double t = p.data()[k];
    if ((p.array() >= t).select(p.array(), 0.0).sum() >= 0.5 * p.sum()) best = std::max(best, t);
  }
  EXPECT_DOUBLE_EQ(region.threshold_per_m2(), best);
  EXPECT_GE(region.targetMass(), 0.5);
  EXPECT_LT(region.targetMass(), 0.52);
  const PointArray x = samplesOf(grid, p, 5000, 9);
  int inside = 0;
  for (Eigen::Index i = 0; i < x.rows(); ++i)
    inside += p(static_cast<int>(x(i, 1) * 64), static_cast<int>(x(i, 0) * 64)) >= best * (1 - 1e-9);
  EXPECT_DOUBLE_EQ(region.pointFraction(x), inside / 5000.0);
}

// Issue 25: the projections of an arena far longer than its cells are wide need bins beyond any
// array (a 1e8 m x 1 m arena overflowed int and crashed in setTarget): refused by checkSizes, which
// the constructor and the configuration's validation share, naming the cause and the limit.
TEST(SlicedWasserstein, ProjectionsTooLargeForAnyArrayAreRefusedNotBuilt) {
  for (const double width : {1e4, 1e6, 1e8}) {
    const Grid grid{64, 64, width, 1.0};
    try {
      SlicedWasserstein sliced(grid, 10);
      FAIL() << width << " m: built";
    } catch (const InputError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("sliced Wasserstein"), std::string::npos) << what;
      EXPECT_NE(what.find("2.68e+08 allowed"), std::string::npos) << what;
      EXPECT_NE(what.find("64 x 64 cells over"), std::string::npos) << what;
    }
  }
  // The bound is not vacuous: the paper's grid at the most directions is far inside it.
  EXPECT_NO_THROW(SlicedWasserstein::checkSizes(Grid{4096, 4096, 1.0, 1.0}, 1000000, SlicedWassersteinOptions{180, 4},
                                                "test"));
}

}  // namespace
}  // namespace swarm::control

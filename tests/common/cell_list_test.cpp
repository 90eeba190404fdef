// common/cell_list: the radius query and the pair pass against brute force, points outside the
// bounds included (they go to the border cells).
#include <swarm/common/cell_list.hpp>
#include <swarm/common/rng.hpp>
#include <swarm/common/spatial_hash.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <set>
#include <utility>
#include <vector>

namespace swarm {
namespace {

// n points over [-0.1, 1.1]^2 (a tenth of them outside the 1 m x 1 m bounds), a few on one spot.
PointArray scatter(int n, std::uint64_t seed) {
  Rng rng(seed);
  PointArray x(n, 2);
  for (int i = 0; i < n; ++i) x.row(i) << rng.uniform(-0.1, 1.1), rng.uniform(-0.1, 1.1);
  x.row(1) = x.row(0);  // coincident points are within any radius
  return x;
}

std::set<std::pair<int, int>> bruteForcePairs(const PointArray& x, double radius) {
  std::set<std::pair<int, int>> pairs;
  for (int i = 0; i < x.rows(); ++i)
    for (int j = i + 1; j < x.rows(); ++j)
      if ((x.row(i) - x.row(j)).squaredNorm() < radius * radius) pairs.insert({i, j});
  return pairs;
}

// What a visit is told about the pair (i, j): the offset p_j - p_i and its squared length.
void expectOffset(const PointArray& x, int i, int j, double dx, double dy, double d2) {
  EXPECT_DOUBLE_EQ(dx, x(j, 0) - x(i, 0));
  EXPECT_DOUBLE_EQ(dy, x(j, 1) - x(i, 1));
  EXPECT_DOUBLE_EQ(d2, dx * dx + dy * dy);
}

// check(x, cells, radius, close pairs) for 800 scattered points at three radii, cells built for each.
template <class Check>
void atThreeRadii(std::uint64_t seed, Check&& check) {
  const PointArray x = scatter(800, seed);
  for (const double radius : {0.01, 0.07, 0.3}) {
    CellList cells(1.0, 1.0, radius, 800);
    cells.build(x);
    check(x, cells, radius, bruteForcePairs(x, radius));
  }
}

TEST(CellList, QueryFindsEveryPointWithinTheRadiusOnce) {
  atThreeRadii(3, [](const PointArray& x, const CellList& cells, double radius, const auto& pairs) {
    for (int i = 0; i < x.rows(); ++i) {
      std::vector<int> got;
      cells.forEachWithin(x(i, 0), x(i, 1), radius, i, [&](int j, double dx, double dy, double d2) {
        expectOffset(x, i, j, dx, dy, d2);
        got.push_back(j);
      });
      std::sort(got.begin(), got.end());
      std::vector<int> want;
      for (int j = 0; j < x.rows(); ++j)
        if (pairs.count({std::min(i, j), std::max(i, j)}) != 0) want.push_back(j);
      ASSERT_EQ(got, want) << "point " << i << ", radius " << radius;
    }
  });
}

TEST(CellList, PairPassVisitsEveryClosePairOnceOverAnySplitOfTheCells) {
  atThreeRadii(4, [](const PointArray& x, const CellList& cells, double radius, const auto& want) {
    ASSERT_GT(want.size(), 0u);
    // The whole range at once, and cut into uneven pieces (as chunks of a parallel pass are).
    for (const int pieces : {1, 3, 7}) {
      std::vector<std::pair<int, int>> got;
      for (int p = 0; p < pieces; ++p)
        cells.forEachPairWithin(radius, cells.cellCount() * p / pieces, cells.cellCount() * (p + 1) / pieces,
                                [&](int i, int j, double dx, double dy, double d2) {
                                  EXPECT_NE(i, j);
                                  expectOffset(x, i, j, dx, dy, d2);
                                  got.push_back({std::min(i, j), std::max(i, j)});
                                });
      const std::set<std::pair<int, int>> unique(got.begin(), got.end());
      EXPECT_EQ(unique.size(), got.size()) << "a pair came twice, radius " << radius;
      EXPECT_EQ(unique, want) << "radius " << radius << ", " << pieces << " pieces";
    }
  });
}

// Issue 25: in a strip far longer than wide the cells had the shorter side's size, so a 1e8 m x 1 m
// arena asked for 1e10 cells (an int overflow). The count is bounded by 12 N + 1, whatever the shape,
// and the queries still find what brute force finds.
TEST(CellList, CellCountIsBoundedInAStripFarLongerThanWide) {
  for (const double width : {1.0, 1e3, 1e8, 1e300}) {
    const CellList cells(width, 1.0, 0.01, 10);
    EXPECT_LE(cells.cellCount(), 12 * 10 + 1) << width;
    EXPECT_GE(cells.cellCount(), 1) << width;
  }
  PointArray x(3, 2);
  x << 0.0, 0.5, 5e7, 0.5, 5e7 + 1e-3, 0.5;
  CellList cells(1e8, 1.0, 0.01, 3);
  cells.build(x);
  std::vector<int> near;
  cells.forEachWithin(5e7, 0.5, 0.01, 1, [&](int j, double, double, double) { near.push_back(j); });
  EXPECT_EQ(near, std::vector<int>{2});
  EXPECT_THROW(CellList(std::numeric_limits<double>::infinity(), 1.0, 0.1, 3), ContractError);
}

// Issue 25 (found by UBSan in the second pass): a spatial hash of cells of 1e-40 m (the robots of
// --radius 1e-40, hashed by the placement check before the Box2D range refuses them) cast 5e39
// cells to long and overflowed the neighbour index. Cells far out are clamped; queries still find.
TEST(SpatialHash, CoordinatesFarBeyondTheCellSizeNeitherOverflowNorHide) {
  SpatialHash hash(1e-40, 3);
  hash.insert(0, 0.5, 0.5);
  hash.insert(1, -0.5, 1e300);
  hash.insert(2, std::numeric_limits<double>::quiet_NaN(), 0.0);
  std::vector<int> seen;
  hash.anyNear(0.5, 0.5, [&](int j) {
    seen.push_back(j);
    return false;
  });
  EXPECT_NE(std::find(seen.begin(), seen.end(), 0), seen.end());
  seen.clear();
  hash.anyNear(-0.5, 1e300, [&](int j) {
    seen.push_back(j);
    return false;
  });
  EXPECT_NE(std::find(seen.begin(), seen.end(), 1), seen.end());
}

}  // namespace
}  // namespace swarm

#include <swarm/common/lanes.hpp>
#include <swarm/common/rng.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <limits>

namespace swarm {
namespace {

// |a - b| in units of b's last place.
double ulps(double a, double b) {
  return std::abs(a - b) / (std::nextafter(b, std::numeric_limits<double>::infinity()) - b);
}

void expOf(double a, double b, double c, double d, Lanes& y) {
  const Lanes x = {a, b, c, d};
  expLanes(x, y);
}

TEST(ExpLanes, WithinTwoUlpOfStdExpOverItsRange) {
  Rng rng(3);
  double worst = 0.0;
  for (int i = 0; i < 200000; ++i) {
    // Mostly the KDE's arguments (a few tens either side of 0), and the whole range.
    const double scale = i % 4 == 0 ? 708.0 : 40.0;
    const Lanes x = {rng.uniform(-scale, scale), rng.uniform(-scale, scale), rng.uniform(-1.0, 1.0),
                     rng.uniform(-1e-3, 1e-3)};
    Lanes y;
    expLanes(x, y);
    for (int l = 0; l < 4; ++l) worst = std::max(worst, ulps(y[l], std::exp(x[l])));
  }
  RecordProperty("worst_ulps", std::to_string(worst));
  std::printf("[ info     ] expLanes: worst %.2f ulp of std::exp\n", worst);
  EXPECT_LE(worst, 2.0);
  // Exact where it must be, and the lanes are independent.
  Lanes y;
  expOf(0.0, 1.0, -1.0, std::log(2.0), y);
  EXPECT_EQ(y[0], 1.0);
  EXPECT_LE(ulps(y[1], std::exp(1.0)), 1.0);
  EXPECT_LE(ulps(y[2], std::exp(-1.0)), 1.0);
  EXPECT_LE(ulps(y[3], 2.0), 1.0);
}

TEST(ExpLanes, ClampsOutsideTheNormalRangeInsteadOfWrappingTheExponent) {
  Lanes y;
  expOf(-1e6, 1e6, -708.0, 709.0, y);
  EXPECT_GT(y[0], 0.0);
  EXPECT_LE(y[0], std::exp(-707.0));  // e^-708, not a wrapped exponent
  EXPECT_TRUE(std::isfinite(y[1]));
  EXPECT_GT(y[1], std::exp(708.0));
  EXPECT_LE(ulps(y[2], std::exp(-708.0)), 2.0);
  EXPECT_LE(ulps(y[3], std::exp(709.0)), 2.0);
}

}  // namespace
}  // namespace swarm

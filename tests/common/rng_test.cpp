#include <swarm/common/rng.hpp>

#include <gtest/gtest.h>

#include <cmath>

namespace swarm {
namespace {

TEST(RngNormalFast, IsStandardNormalAndLeavesTheOtherMethodsAlone) {
  Rng a(42), b(42);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(a.normal(), b.normal());  // polar stream unchanged
  Rng rng(7);
  const int n = 2000000;
  double s1 = 0, s2 = 0, s4 = 0;
  int beyond_r = 0, beyond_2 = 0;
  for (int i = 0; i < n; ++i) {
    const double x = rng.normalFast();
    ASSERT_TRUE(std::isfinite(x));
    s1 += x;
    s2 += x * x;
    s4 += x * x * x * x;
    beyond_r += std::abs(x) > 3.442619855899;
    beyond_2 += std::abs(x) > 2.0;
  }
  EXPECT_NEAR(s1 / n, 0.0, 0.004);
  EXPECT_NEAR(s2 / n, 1.0, 0.005);
  EXPECT_NEAR(s4 / n, 3.0, 0.03);
  EXPECT_NEAR(beyond_2 / double(n), 0.0455003, 0.0008);   // 2 (1 - Phi(2))
  EXPECT_NEAR(beyond_r / double(n), 5.76e-4, 0.0001);     // 2 (1 - Phi(3.4426)): the tail path
  EXPECT_NE(Rng::streamSeed(1, 0), Rng::streamSeed(1, 1));
  EXPECT_NE(Rng::streamSeed(1, 0), Rng::streamSeed(2, 0));
}

}  // namespace
}  // namespace swarm

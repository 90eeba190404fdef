#include <swarm/control/packing.hpp>

#include "alloc_counter.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace swarm::control {
namespace {

// Disc area of n robots of radius r.
double discArea(int n, double r) { return n * std::numbers::pi * r * r; }

TEST(PackingTest, WarnsForAnInfeasiblePeakAndNotForAFeasibleOne) {
  const Grid g{64, 64, 1.0, 1.0};
  TargetOptions options;
  options.smoothing_m = 0.0;
  const GridField corner = makeTargetDensity("corner", g, CellMask(), options);
  // 1024 robots of 5 mm: 8% of the arena; the corner's peak is ~10x the mean density.
  const PackingCheck loose = checkPacking(corner, discArea(1024, 0.005));
  EXPECT_TRUE(loose.feasible) << loose.required_area_fraction;
  // 1024 robots of 12 mm cover 46%: the peak asks for several times the packing limit.
  const PackingCheck tight = checkPacking(corner, discArea(1024, 0.012));
  EXPECT_FALSE(tight.feasible);
  const std::string text = describeInfeasibility(tight);
  EXPECT_NE(text.find("0.9069"), std::string::npos) << text;
  EXPECT_NE(text.find("area fraction"), std::string::npos) << text;
}

// The limit itself: the densest packing of equal discs is hexagonal (Thue), one disc of area pi r^2
// per hexagon of area 2 sqrt(3) r^2, so pi / (2 sqrt 3) = 0.906899682; the constant is that to 4 digits.
TEST(PackingTest, LimitIsTheHexagonalPackingFraction) {
  EXPECT_NEAR(kHexagonalPackingFraction, 0.906899682, 5e-5);
  EXPECT_GT(kHexagonalPackingFraction, std::numbers::pi / 4);  // denser than square packing (0.785)
}

// Worked by hand on a target whose peak is known exactly: 4 x 4 cells of 1/16 m^2, fifteen at
// 0.8 /m^2 and one at 4.0 /m^2 (mass (15 * 0.8 + 4) / 16 = 1). 1024 robots of 12 mm cover
// 1024 pi 0.012^2 = 0.46324669 m^2, so the peak asks for 4.0 * 0.46324669 = 1.8529867 (infeasible)
// and the cap is 0.9069 / 0.46324669 = 1.9577042 /m^2; robots of 5 mm (0.08042477 m^2) need
// 0.3216991 there (feasible). Tolerances: the last printed digit.
TEST(PackingTest, RequiredFractionAndCapOfAHandWorkedTarget) {
  const Grid g{4, 4, 1.0, 1.0};
  GridField p = GridField::Constant(4, 4, 0.8);
  p(2, 1) = 4.0;
  ASSERT_NEAR(integrate(g, p), 1.0, 1e-15);
  const PackingCheck tight = checkPacking(p, 1024 * std::numbers::pi * 0.012 * 0.012);
  EXPECT_NEAR(tight.peak_density_per_m2, 4.0, 1e-15);
  EXPECT_NEAR(tight.required_area_fraction, 1.8529867, 1e-7);
  EXPECT_NEAR(tight.cap_density_per_m2, 1.9577042, 1e-7);
  EXPECT_FALSE(tight.feasible);
  const PackingCheck loose = checkPacking(p, 1024 * std::numbers::pi * 0.005 * 0.005);
  EXPECT_NEAR(loose.required_area_fraction, 0.3216991, 1e-7);
  EXPECT_TRUE(loose.feasible);
}

TEST(PackingTest, CappedTargetRespectsTheCapAndHasMassOne) {
  const Grid g{64, 48, 1.5, 1.0};
  for (const char* spec : {"corner", "two-blobs", "ring", "text:A"}) {
    GridField p = makeTargetDensity(spec, g, CellMask(), TargetOptions());
    const GridField original = p;
    const double cap = 0.5 * p.maxCoeff();
    capDensityInPlace(g, p, cap);
    EXPECT_LE(p.maxCoeff(), cap * (1 + 1e-12)) << spec;
    EXPECT_NEAR(integrate(g, p), 1.0, 1e-12) << spec;
    // Water-filling: uncapped cells were all raised by the same amount.
    double lambda = -1.0;
    for (Eigen::Index k = 0; k < p.size(); ++k) {
      if (p.data()[k] >= cap * (1 - 1e-12)) continue;
      const double raise = p.data()[k] - original.data()[k];
      if (lambda < 0) lambda = raise;
      EXPECT_NEAR(raise, lambda, 1e-9 * cap) << spec;
    }
    EXPECT_GT(lambda, 0.0) << spec;
  }
}

TEST(PackingTest, FeasibleTargetIsUnchangedAndMaskedCellsKeepTheirValue) {
  const Grid g{32, 32, 1.0, 1.0};
  CellMask mask = CellMask::Zero(g.ny, g.nx);
  mask.block(0, 0, 4, 4).setOnes();
  GridField p = makeTargetDensity("corner", g, mask, TargetOptions());
  const GridField original = p;
  capDensityInPlace(g, p, 2.0 * p.maxCoeff(), &mask);
  EXPECT_EQ(p, original);
  capDensityInPlace(g, p, 0.4 * p.maxCoeff(), &mask);
  for (int iy = 0; iy < 4; ++iy)
    for (int ix = 0; ix < 4; ++ix) EXPECT_DOUBLE_EQ(p(iy, ix), original(iy, ix));
  EXPECT_NEAR(integrate(g, p), 1.0, 1e-12);
}

TEST(PackingTest, ImpossibleCapThrowsAndCappingAllocatesNothing) {
  const Grid g{32, 32, 1.0, 1.0};
  GridField p = makeTargetDensity("corner", g, CellMask(), TargetOptions());
  GridField q = p;
  EXPECT_THROW(capDensityInPlace(g, q, 0.9, nullptr), InputError);  // mass 1 needs density >= 1 somewhere
  q = p;
  EXPECT_EQ(swarm::test::countAllocations([&] { capDensityInPlace(g, q, 0.5 * p.maxCoeff()); }), 0u);
}

}  // namespace
}  // namespace swarm::control

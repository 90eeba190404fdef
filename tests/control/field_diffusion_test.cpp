// control/field_diffusion: the coefficient D(p) = D_mean / (p A) and its bounds by hand; the walk of
// ideal point robots that sense only p* (Ito steps, reflecting walls) has p* as its stationary density
// (a chi-square against the bin masses, which a wrong coefficient fails), and its steady-state error
// falls like 1/sqrt(N) (the slope of log error against log N over four N).
#include <swarm/common/rng.hpp>
#include <swarm/control/bins.hpp>
#include <swarm/control/field_diffusion.hpp>

#include "alloc_counter.hpp"

#include "../common/input_error_text.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <numbers>
#include <string>
#include <vector>

namespace swarm::control {
namespace {

// p* ~ 1 + 0.6 cos(pi x) cos(pi y) on a 16 x 16 grid over the unit square: 0.4 to 1.6 times the mean.
GridField cosineTarget(const Grid& g) {
  GridField p(g.ny, g.nx);
  for (int iy = 0; iy < g.ny; ++iy)
    for (int ix = 0; ix < g.nx; ++ix)
      p(iy, ix) = 1.0 + 0.6 * std::cos(std::numbers::pi * g.cellCenterX(ix) / g.width_m) *
                            std::cos(std::numbers::pi * g.cellCenterY(iy) / g.height_m);
  return p / integrate(g, p);
}

TEST(FieldDiffusionLaw, CoefficientIsInverseToTheSensedTargetWithItsBounds) {
  const Grid g{4, 2, 2.0, 1.0};  // area 2 m^2, mean density 0.5 /m^2
  GridField p(2, 4);
  p << 0.25, 0.5, 0.5, 0.5,
      0.75, 0.5, 0.5, 0.5;
  const FieldDiffusionLaw law(g, p, {0.01, 0.0});
  // Cells of 0.25 m^2: the mass is already 1, the mean density 1/A = 0.5, p* in [0.25, 0.75].
  EXPECT_NEAR(law.diffusionFor(0.5), 0.01, 1e-15);        // at the mean: D_mean
  EXPECT_NEAR(law.diffusionFor(0.25), 0.02, 1e-15);       // half the mean: twice D_mean
  EXPECT_NEAR(law.maxDiffusion_m2_per_s(), 0.02, 1e-15);  // at p*_min = 0.25
  EXPECT_NEAR(law.minDiffusion_m2_per_s(), 0.01 / 1.5, 1e-15);
  EXPECT_NEAR(law.diffusionFor(0.01), 0.02, 1e-15);       // clamped at the target's range
  EXPECT_NEAR(law.diffusionFor(5.0), 0.01 / 1.5, 1e-15);
  EXPECT_NEAR(law.diffusionFor(std::nan("")), 0.02, 1e-15);
  EXPECT_NEAR(law.maxTimeStep_s(0.02), 0.0004 / 0.04, 1e-15);  // step^2 / (2 D_max)
  const Vec2 v = law.velocityCommand(0.5, 0.02, 1.0, -2.0);
  EXPECT_NEAR(v.x(), std::sqrt(2 * 0.01 / 0.02), 1e-14);
  EXPECT_NEAR(v.y(), -2.0 * std::sqrt(2 * 0.01 / 0.02), 1e-14);
  // The plant's own diffusion is subtracted.
  const FieldDiffusionLaw noisy(g, p, {0.01, 0.004});
  EXPECT_NEAR(noisy.velocityCommand(0.5, 0.02, 1.0, 0.0).x(), std::sqrt(2 * 0.006 / 0.02), 1e-14);
  EXPECT_EQ(test::countAllocations([&] { (void)law.velocityCommand(0.3, 0.02, 0.1, 0.2); }), 0u);
  // A cap between D_min and D_max binds below D_mean / (cap A) = 0.01 / (0.015 * 2) = 1/3 per m^2.
  const FieldDiffusionLaw capped(g, p, {0.01, 0.0, 0.015});
  EXPECT_NEAR(capped.diffusionFor(0.25), 0.015, 1e-15);
  EXPECT_NEAR(capped.diffusionFor(0.5), 0.01, 1e-15);
  EXPECT_NEAR(capped.maxDiffusion_m2_per_s(), 0.015, 1e-15);
  EXPECT_NEAR(capped.cappedBelow_per_m2(), 1.0 / 3.0, 1e-15);
  EXPECT_EQ(law.cappedBelow_per_m2(), 0.0);
  EXPECT_NE(test::inputErrorText([&] { FieldDiffusionLaw(g, p, {0.01, 0.0, 0.005}); }).find("below the smallest"),
            std::string::npos);
  // Refusals.
  const std::string low = test::inputErrorText([&] { FieldDiffusionLaw(g, p, {0.01, 0.02}); });
  EXPECT_NE(low.find("below the plant's own diffusion"), std::string::npos) << low;
  GridField zero = p;
  zero(1, 2) = 0.0;
  EXPECT_NE(test::inputErrorText([&] { FieldDiffusionLaw(g, zero, {}); }).find("row 1, column 2"), std::string::npos);
  EXPECT_NE(test::inputErrorText([&] { FieldDiffusionLaw(g, p, {0.0, 0.0}); }), "");
  EXPECT_THROW(FieldDiffusionLaw(g, GridField::Ones(3, 3), {}), ContractError);
}

double reflectInto(double x, double length) {
  if (x < 0.0) x = -x;
  if (x > length) x = 2.0 * length - x;
  return std::clamp(x, 0.0, length);
}

// Ideal point robots: each period every robot senses p* where it is and steps by
// sqrt(2 D dt) N(0, I); walls reflect. `coefficient` maps the sensed value to D.
template <class Coefficient>
void walk(PointArray& x, const FieldDiffusionLaw& law, const Coefficient& coefficient, double dt, int steps, Rng& rng) {
  const Grid& g = law.grid();
  for (int s = 0; s < steps; ++s)
    for (Eigen::Index i = 0; i < x.rows(); ++i) {
      const double step = std::sqrt(2.0 * coefficient(law.sense(x(i, 0), x(i, 1))) * dt);
      x(i, 0) = reflectInto(x(i, 0) + step * rng.normalFast(), g.width_m);
      x(i, 1) = reflectInto(x(i, 1) + step * rng.normalFast(), g.height_m);
    }
}

PointArray uniformStart(int n, Rng& rng) {
  PointArray x(n, 2);
  for (int i = 0; i < n; ++i) x.row(i) << rng.uniform(), rng.uniform();
  return x;
}

struct WalkSetup {
  Grid grid{16, 16, 1.0, 1.0};
  GridField p_star = cosineTarget(grid);
  FieldDiffusionLaw law{grid, p_star, {1.0, 0.0}};
  BinGrid bins{grid, 4, 4};
  Eigen::VectorXd masses;
  double dt = law.maxTimeStep_s(kMaxStep_m);
  // The largest step 0.04 m = 0.64 cell; the slowest bin-scale mode relaxes in ~190 steps.
  static constexpr double kMaxStep_m = 0.04;
  WalkSetup() { binMasses(bins, p_star, masses); }
};

double chiSquare(const Eigen::VectorXd& fractions, const Eigen::VectorXd& masses, int robots) {
  double chi2 = 0.0;
  for (Eigen::Index k = 0; k < masses.size(); ++k) {
    const double d = (fractions[k] - masses[k]) * robots;
    chi2 += d * d / (masses[k] * robots);
  }
  return chi2;
}

// After ~4 relaxation times from a uniform start, N independent walkers are multinomial over the 16
// bins with the stationary masses, so chi^2 against p*'s masses is chi^2_15 if the stationary density
// is p*: mean 15, P(> 37.7) = 0.001. The Fick-style coefficient D ~ p* (stationary ~ 1/p*) on the
// same walk must fail it by far (power of the check).
TEST(FieldDiffusionLaw, StationaryDensityOfTheWalkIsTheTarget) {
  const WalkSetup s;
  Rng rng(77);
  const int robots = 12000;
  PointArray x = uniformStart(robots, rng);
  walk(x, s.law, [&](double p) { return s.law.diffusionFor(p); }, s.dt, 900, rng);
  Eigen::VectorXd h;
  binHistogram(s.bins, x, h);
  const double chi2 = chiSquare(h, s.masses, robots);
  EXPECT_LT(chi2, 37.7) << "H = " << hellingerDistance(h, s.masses);
  RecordProperty("chi2", std::to_string(chi2));

  const int few = 4000;
  PointArray y = uniformStart(few, rng);
  const double d_mean = s.law.params().diffusion_at_mean_m2_per_s;
  walk(y, s.law, [&](double p) { return d_mean * p / 1.6; }, s.dt, 900, rng);  // D <= D_max still
  binHistogram(s.bins, y, h);
  EXPECT_GT(chiSquare(h, s.masses, few), 300.0);
  RecordProperty("chi2_wrong_coefficient", std::to_string(chiSquare(h, s.masses, few)));
}

// The steady-state error: the Hellinger distance of the bin histogram from p*'s masses, averaged
// over 60 snapshots 20 steps apart after the burn-in, at N = 250, 1000, 4000, 16000. Independent
// walkers at stationarity give E[H] ~ sqrt((K - 1) / (8 N)): slope -1/2 in log-log.
TEST(FieldDiffusionLaw, SteadyStateErrorFallsLikeOneOverSqrtN) {
  const WalkSetup s;
  Rng rng(78);
  std::vector<double> log_n, log_error;
  Eigen::VectorXd h;
  for (const int robots : {250, 1000, 4000, 16000}) {
    PointArray x = uniformStart(robots, rng);
    walk(x, s.law, [&](double p) { return s.law.diffusionFor(p); }, s.dt, 700, rng);
    double mean = 0.0;
    const int snapshots = 60;
    for (int k = 0; k < snapshots; ++k) {
      walk(x, s.law, [&](double p) { return s.law.diffusionFor(p); }, s.dt, 12, rng);
      binHistogram(s.bins, x, h);
      mean += hellingerDistance(h, s.masses) / snapshots;
    }
    // Against the multinomial prediction sqrt(15 / (8 N)) (E[H] is a little below sqrt(E[H^2])).
    EXPECT_NEAR(mean, std::sqrt(15.0 / (8.0 * robots)), 0.2 * std::sqrt(15.0 / (8.0 * robots))) << robots;
    RecordProperty("H_" + std::to_string(robots), std::to_string(mean));
    log_n.push_back(std::log(robots));
    log_error.push_back(std::log(mean));
  }
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const double m = static_cast<double>(log_n.size());
  for (std::size_t k = 0; k < log_n.size(); ++k)
    sx += log_n[k], sy += log_error[k], sxx += log_n[k] * log_n[k], sxy += log_n[k] * log_error[k];
  const double slope = (m * sxy - sx * sy) / (m * sxx - sx * sx);
  EXPECT_NEAR(slope, -0.5, 0.1);
  RecordProperty("slope", std::to_string(slope));
}

}  // namespace
}  // namespace swarm::control

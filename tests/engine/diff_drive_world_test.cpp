// Differential-drive discs: the wheel model's physics (no sideways motion, velocity convergence
// through the tracking laws, collisions), the noise calibration by measurement, determinism.
#include "engine_test_support.hpp"

#include <swarm/common/hash.hpp>
#include <swarm/control/diff_drive_tracking.hpp>
#include <swarm/engine/diff_drive_world.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

namespace swarm::engine {
namespace {

using testing::sameRobots;
constexpr double kPi = std::numbers::pi;

WheelModel defaultWheels(double h = 0.005) {
  WheelModel w;
  w.substep_s = h;
  return w;  // track 8 mm, gain 20 1/s, 50 m/s^2, 0.25 N per wheel: the plant's defaults
}

PointArray onePoint(double x, double y) {
  PointArray p(1, 2);
  p << x, y;
  return p;
}

ScalarArray oneHeading(double theta) { return ScalarArray::Constant(1, theta); }

// A robot driven on a curve (unequal wheels) moves only along its heading: the wheels' sideways
// friction cancels the lateral velocity the turn leaves, every substep.
TEST(DiffDriveWheels, NoSidewaysMotionWithoutALateralPush) {
  for (const double right : {0.1, 0.14}) {  // straight, then a curve of radius ~2.4 cm (1.7 rad/s)
    const WorldDescription d = sameRobots(1, 0.005, 0.01, Arena{4.0, 4.0});
    DiffDriveWorld world(d, defaultWheels(), onePoint(2.0, 2.0), oneHeading(0.3), 1);
    PointArray wheels(1, 2);
    wheels << 0.1, right;
    double worst = 0.0;
    for (int k = 0; k < 400; ++k) {  // 2 s
      world.step(wheels, 1);
      if (k < 20) continue;  // the 0.1 s spin-up
      const double theta = world.headings()(0);
      const double vx = world.velocities()(0, 0), vy = world.velocities()(0, 1);
      const double forward = vx * std::cos(theta) + vy * std::sin(theta);
      const double lateral = -vx * std::sin(theta) + vy * std::cos(theta);
      ASSERT_GT(forward, 0.05);
      worst = std::max(worst, std::abs(lateral) / forward);
    }
    std::printf("right wheel %.2f m/s: largest |lateral| / forward %.2e\n", right, worst);
    EXPECT_LT(worst, 0.01);
  }
}

// Wheels: the forward speed is the wheels' mean and the turn rate their difference over the track.
TEST(DiffDriveWheels, SpeedAndTurnRateFollowTheWheels) {
  const WorldDescription d = sameRobots(1, 0.005, 0.01, Arena{4.0, 4.0});
  DiffDriveWorld world(d, defaultWheels(), onePoint(2.0, 2.0), oneHeading(0.0), 1);
  PointArray wheels(1, 2);
  wheels << 0.08, 0.12;
  world.step(wheels, 200);  // 1 s
  EXPECT_NEAR(world.velocities().row(0).norm(), 0.10, 0.002);
  EXPECT_NEAR(world.angularVelocities()(0), 0.04 / 0.008, 0.05);
}

// Commanded to a fixed velocity through each tracking law from a heading 90 degrees off, the robot's
// velocity is within 5% of the command after the documented time (docs/engine.md): 0.5 s
// (measured 0.235 s offset, 0.245 s turn).
TEST(DiffDriveWheels, ConvergesToACommandedVelocityWithinTheDocumentedTime) {
  for (const auto law : {control::DiffDriveLaw::Offset, control::DiffDriveLaw::TurnThenDrive}) {
    const WorldDescription d = sameRobots(1, 0.005, 0.01, Arena{4.0, 4.0});
    DiffDriveWorld world(d, defaultWheels(), onePoint(1.0, 2.0), oneHeading(kPi / 2), 1);
    control::DiffDriveTracking tracking;
    tracking.law = law;
    control::DiffDriveTrackerState state;
    PointArray target(1, 2), wheels(1, 2);
    target << 0.1, 0.0;
    double converged_s = -1.0;
    for (int k = 1; k <= 400; ++k) {
      control::computeWheelSpeeds(tracking, target, world.headingDirections(), nullptr, state, wheels);
      world.step(wheels, 1);
      const double error = (world.velocities().row(0) - target.row(0)).norm() / 0.1;
      if (error > 0.05) converged_s = -1.0;
      else if (converged_s < 0.0) converged_s = k * 0.005;
    }
    std::printf("law %d: within 5%% from %.3f s on\n", static_cast<int>(law), converged_s);
    EXPECT_GT(converged_s, 0.0);
    EXPECT_LT(converged_s, 0.5);
  }
}

// Two robots driven head-on: they meet, push at full wheel force and stop. The overlap stays under
// the documented bound (docs/engine.md): under 5% of r at impact and while pushing (measured 0.014 r
// for both at the defaults; Box2D resolves dynamic pairs after the fact, so a faster approach
// overlaps more at impact: 0.1 r at a 100 1/s wheel gain).
TEST(DiffDriveWheels, HeadOnCollisionDoesNotInterpenetrate) {
  const WorldDescription d = sameRobots(2, 0.005, 0.01, Arena{1.0, 1.0});
  PointArray start(2, 2);
  start << 0.45, 0.5, 0.55, 0.5;
  ScalarArray headings(2);
  headings << 0.0, kPi;
  DiffDriveWorld world(d, defaultWheels(), start, headings, 1);
  PointArray wheels = PointArray::Constant(2, 2, 0.1);
  double deepest = 0.0, deepest_pushing = 0.0;
  int touching_steps = 0;
  for (int k = 0; k < 600; ++k) {  // 3 s: they meet after ~0.45 s and keep pushing
    world.step(wheels, 1);
    const double overlap = world.contacts().max_penetration_m;
    deepest = std::max(deepest, overlap);
    if (k >= 200) deepest_pushing = std::max(deepest_pushing, overlap);
    touching_steps += world.contacts().touching_pairs > 0 ? 1 : 0;
  }
  const double gap = (world.positions().row(1) - world.positions().row(0)).norm();
  std::printf("head-on at 0.1 m/s each: deepest overlap %.4f r (impact), %.4f r (pushing); centre distance %.4f r\n",
              deepest / 0.005, deepest_pushing / 0.005, gap / 0.005);
  EXPECT_GT(touching_steps, 300);
  EXPECT_LT(deepest, 0.05 * 0.005);
  EXPECT_LT(deepest_pushing, 0.05 * 0.005);
  EXPECT_GT(gap, 2.0 * 0.005 * 0.98);
}

// A hard sideways push beyond the wheels' friction shoves the robot sideways (it slides).
TEST(DiffDriveWheels, SidewaysFrictionIsLimited) {
  WorldDescription d = sameRobots(2, 0.005, 0.01, Arena{1.0, 1.0});
  PointArray start(2, 2);
  start << 0.5, 0.5, 0.5, 0.4;
  ScalarArray headings(2);
  headings << 0.0, kPi / 2;  // robot 1 drives up into robot 0's side
  WheelModel weak = defaultWheels();
  weak.max_lateral_force_N = 0.02;
  DiffDriveWorld world(d, weak, start, headings, 1);
  PointArray wheels(2, 2);
  wheels << 0.0, 0.0, 0.3, 0.3;
  int sliding = 0;
  for (int k = 0; k < 400; ++k) {
    world.step(wheels, 1);
    sliding += world.slidingCount();
  }
  std::printf("pushed robot moved %.4f m sideways\n", world.positions()(0, 1) - 0.5);
  EXPECT_GT(sliding, 0);
  EXPECT_GT(world.positions()(0, 1) - 0.5, 0.02);
}

// Free robots whose wheels hold still diffuse with MSD = 4 sigma t (calibrated wheel noise).
double measuredDiffusionRatio(double sigma, double h, int robots, double window_s) {
  WorldDescription d = sameRobots(robots, 0.005, 0.01, Arena{8.0, 8.0});
  d.noise.sigma_m2_per_s = sigma;
  Rng rng(5);
  const PointArray start = sampleRobotPositions(d, {}, rng);
  ScalarArray headings(robots);
  for (int i = 0; i < robots; ++i) headings(i) = (2.0 * rng.uniform() - 1.0) * kPi;
  DiffDriveWorld world(d, defaultWheels(h), start, headings, 11);
  const PointArray still = PointArray::Zero(robots, 2);
  world.step(still, static_cast<int>(std::lround(0.5 / h)));  // warm-up
  const PointArray x0 = world.positions();
  world.step(still, static_cast<int>(std::lround(window_s / h)));
  const double msd = (world.positions() - x0).rowwise().squaredNorm().mean();
  return msd / (4.0 * sigma * window_s);
}

// Where the linearised calibration holds (per-substep rotation noise well under a radian, sideways
// friction not saturated: docs/engine.md says where it does not). 1,500 robots: the MSD's sampling
// error is 2.6%.
TEST(DiffDriveNoise, FreeRobotsHoldingStillDiffuseWithSigma) {
  struct Case {
    double sigma, h;
  } cases[] = {{1e-4, 0.005}, {2e-5, 0.002}, {5e-4, 0.005}};  // the last: the paper's sigma, 0.37 rad a substep
  for (const Case& c : cases) {
    const double ratio = measuredDiffusionRatio(c.sigma, c.h, 1500, 4.0);
    const double sw = wheelNoiseStd(c.sigma, defaultWheels(c.h), 0.005);
    std::printf("sigma %.1e, h %.3f s: MSD / (4 sigma t) = %.3f (wheel noise std %.3f m/s, turn %.3f rad a substep)\n",
                c.sigma, c.h, ratio, sw, wheelNoiseTurnPerSubstep(sw * sw, defaultWheels(c.h), 0.005));
    EXPECT_NEAR(ratio, 1.0, 0.10);
  }
}

// Beyond the calibrated range (the plant warns there): at sigma = 2e-3 with 5 mm robots the noise
// turns a robot by ~1.35 rad per substep, Box2D's per-step rotation and translation clamps cut in,
// and free robots diffuse at 2.3x sigma (measured).
TEST(DiffDriveNoise, OutsideTheCalibratedRangeTheWarningIsWarranted) {
  const WheelModel w = defaultWheels(0.005);
  const double s = wheelNoiseStd(2e-3, w, 0.005);
  EXPECT_GT(wheelNoiseTurnPerSubstep(s * s, w, 0.005), kWheelNoiseCalibratedTurnRad);
  const double inside = wheelNoiseStd(5e-4, w, 0.005);
  EXPECT_LT(wheelNoiseTurnPerSubstep(inside * inside, w, 0.005), kWheelNoiseCalibratedTurnRad);
  const double ratio = measuredDiffusionRatio(2e-3, 0.005, 500, 4.0);
  std::printf("sigma 2e-3 (outside): MSD / (4 sigma t) = %.3f\n", ratio);
  EXPECT_GT(std::abs(ratio - 1.0), 0.10);
}

// Without turning the calibration is twice a holonomic axis: 8 sigma / h per wheel.
TEST(DiffDriveNoise, CalibrationReducesToTheOneAxisFormulaWithoutTurning) {
  WheelModel w = defaultWheels(0.005);
  const double sigma = 1e-8;  // tiny noise: hardly any turning within a forward correlation time
  EXPECT_NEAR(wheelNoiseStd(sigma, w, 0.005), std::sqrt(8.0 * sigma / 0.005), 1e-3 * std::sqrt(8.0 * sigma / 0.005));
  EXPECT_GT(wheelNoiseStd(5e-4, w, 0.005), std::sqrt(8.0 * 5e-4 / 0.005));  // turning shortens the runs
  EXPECT_NEAR(wheelNoiseMsdPerSubstep(std::pow(wheelNoiseStd(5e-4, w, 0.005), 2), w, 0.005), 4.0 * 5e-4 * 0.005, 1e-12);
}

std::uint64_t runSeeded(std::uint64_t seed) {
  WorldDescription d = sameRobots(200, 0.005, 0.01);
  d.noise.sigma_m2_per_s = 1e-4;
  Rng rng(99);
  const PointArray start = sampleRobotPositions(d, {}, rng);
  ScalarArray headings(200);
  for (int i = 0; i < 200; ++i) headings(i) = rng.uniform() * 2.0 * kPi;
  DiffDriveWorld world(d, defaultWheels(0.002), start, headings, seed);
  control::DiffDriveTracking tracking;
  control::DiffDriveTrackerState state;
  PointArray v_ref(200, 2), wheels(200, 2);
  for (int k = 0; k < 1000; ++k) {
    testing::velocitiesToward(world.positions(), {0.5, 0.5}, 0.2, 0.05, v_ref);
    control::computeWheelSpeeds(tracking, v_ref, world.headingDirections(), nullptr, state, wheels);
    world.step(wheels, 1);
  }
  return hashArray(world.positions()) ^ hashArray(world.headings());
}

TEST(DiffDriveDeterminism, SameSeedSameStateBitForBit) {
  const std::uint64_t a = runSeeded(42);
  EXPECT_EQ(a, runSeeded(42));
  EXPECT_NE(a, runSeeded(43));
  EXPECT_EQ(a, 0x68f077b384c4ec66ull) << std::hex << "hash 0x" << a;  // pinned: Debian's Box2D 2.4.1, x86-64
}

TEST(DiffDriveWorldInput, RejectsWheelsOutsideTheRobotAndAnOvershootingServo) {
  const WorldDescription d = sameRobots(1, 0.005, 0.01);
  WheelModel wide = defaultWheels();
  wide.track_m = 0.011;
  EXPECT_THROW(DiffDriveWorld(d, wide, onePoint(0.5, 0.5), oneHeading(0), 1), InputError);
  WheelModel stiff = defaultWheels();
  stiff.wheel_gain_per_s = 250.0;  // 250 * 0.005 = 1.25
  try {
    validateWheelModel(stiff, d);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("wheel_gain_per_s = 250"), std::string::npos) << e.what();
  }
}

TEST(DiffDriveWorldInput, FrozenRobotStaysPut) {
  const WorldDescription d = sameRobots(1, 0.005, 0.01);
  DiffDriveWorld world(d, defaultWheels(), onePoint(0.5, 0.5), oneHeading(0), 1);
  world.freezeRobot(0);
  PointArray wheels = PointArray::Constant(1, 2, 0.2);
  world.step(wheels, 50);
  EXPECT_NEAR(world.positions()(0, 0), 0.5, 1e-6);
  EXPECT_EQ(world.velocities().row(0).norm(), 0.0);
  EXPECT_THROW(world.freezeRobot(1), ContractError);
}

}  // namespace
}  // namespace swarm::engine

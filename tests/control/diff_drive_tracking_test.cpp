// The diff-drive tracking laws from hand-written targets and headings, and a kinematic unicycle
// (x' = u f, theta' = w) driven by them to check what they do over time.
#include <swarm/control/diff_drive_tracking.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace swarm::control {
namespace {

constexpr double kPi = std::numbers::pi;

struct Wheels {
  double left, right;
};

Wheels wheelsFor(const DiffDriveTracking& t, double vx, double vy, double heading, signed char* reversing = nullptr) {
  signed char local = 0;
  double w[2];
  wheelSpeedsFor(t, vx, vy, heading, reversing ? *reversing : local, w);
  return {w[0], w[1]};
}

TEST(DiffDriveTracking, WrapAngle) {
  EXPECT_NEAR(wrapAngle(3 * kPi), kPi, 1e-12);
  EXPECT_NEAR(wrapAngle(-kPi), kPi, 1e-12);
  EXPECT_NEAR(wrapAngle(0.5 - 4 * kPi), 0.5, 1e-12);
}

TEST(DiffDriveTracking, OffsetLawLinearisesThePointAhead) {
  DiffDriveTracking t;  // offset 4 mm, track 8 mm
  Wheels w = wheelsFor(t, 0.1, 0.0, 0.0);
  EXPECT_DOUBLE_EQ(w.left, 0.1);
  EXPECT_DOUBLE_EQ(w.right, 0.1);
  // Target to the left: no forward speed, turn rate 0.1 / 0.004 = 25 rad/s, wheels -/+ 25 * 0.004.
  w = wheelsFor(t, 0.0, 0.1, 0.0);
  EXPECT_NEAR(w.left, -0.1, 1e-12);
  EXPECT_NEAR(w.right, 0.1, 1e-12);
  // The point ahead moves with the target: u f + d w n = v for any heading.
  const double heading = 0.7, vx = 0.05, vy = 0.03;
  w = wheelsFor(t, vx, vy, heading);
  const double u = 0.5 * (w.left + w.right), turn = (w.right - w.left) / t.track_m;
  EXPECT_NEAR(u * std::cos(heading) - t.offset_m * turn * std::sin(heading), vx, 1e-12);
  EXPECT_NEAR(u * std::sin(heading) + t.offset_m * turn * std::cos(heading), vy, 1e-12);
}

TEST(DiffDriveTracking, TargetBehindTurnsInsteadOfReversingUnlessAllowed) {
  for (const auto law : {DiffDriveLaw::Offset, DiffDriveLaw::TurnThenDrive}) {
    DiffDriveTracking t;
    t.law = law;
    Wheels w = wheelsFor(t, -0.1, 0.0, 0.0);  // exactly behind
    EXPECT_NEAR(w.left + w.right, 0.0, 1e-12) << "no forward or backward speed";
    EXPECT_GT(w.right - w.left, 0.0) << "turns (left, by convention at exactly behind)";
    t.allow_reverse = true;
    w = wheelsFor(t, -0.1, 0.0, 0.0);
    EXPECT_NEAR(w.left, -0.1, 1e-12);
    EXPECT_NEAR(w.right, -0.1, 1e-12);
  }
}

// A unicycle pointing away from its target: it turns around and then drives toward it; its forward
// speed is never negative (it does not back away for ever).
TEST(DiffDriveTracking, RobotPointingAwayTurnsAroundAndDrives) {
  for (const auto law : {DiffDriveLaw::Offset, DiffDriveLaw::TurnThenDrive, DiffDriveLaw::Kilobot}) {
    DiffDriveTracking t;
    t.law = law;
    double x = 0.0, y = 0.0, heading = kPi - 0.01;
    const double h = 0.001;
    double most_negative_forward = 0.0;
    for (int k = 0; k < 3000; ++k) {
      const double vx = 0.1, vy = 0.0;  // target: +x
      const Wheels w = wheelsFor(t, vx, vy, heading);
      const double u = 0.5 * (w.left + w.right), turn = (w.right - w.left) / t.track_m;
      most_negative_forward = std::min(most_negative_forward, u);
      x += h * u * std::cos(heading);
      y += h * u * std::sin(heading);
      heading = wrapAngle(heading + h * turn);
    }
    EXPECT_GE(most_negative_forward, 0.0) << static_cast<int>(law);
    EXPECT_LT(std::abs(wrapAngle(heading)), 0.31) << static_cast<int>(law);
    EXPECT_GT(x, 0.0) << static_cast<int>(law);
  }
}

TEST(DiffDriveTracking, TurnThenDriveSlowsWithTheHeadingError) {
  DiffDriveTracking t;
  t.law = DiffDriveLaw::TurnThenDrive;
  Wheels w = wheelsFor(t, 0.0, 0.1, 0.0);  // 90 degrees off: cos+ = 0, turn = 20 * pi/2
  EXPECT_NEAR(w.left + w.right, 0.0, 1e-12);
  EXPECT_NEAR(w.right - w.left, t.track_m * 20.0 * kPi / 2, 1e-12);
  w = wheelsFor(t, 0.1 * std::cos(0.2), 0.1 * std::sin(0.2), 0.0);
  EXPECT_NEAR(0.5 * (w.left + w.right), 0.1 * std::cos(0.2), 1e-12);
}

TEST(DiffDriveTracking, ReversingHasHysteresis) {
  DiffDriveTracking t;
  t.law = DiffDriveLaw::TurnThenDrive;
  t.allow_reverse = true;
  signed char reversing = 0;
  const double deg = kPi / 180;
  wheelsFor(t, std::cos(95 * deg), std::sin(95 * deg), 0.0, &reversing);
  EXPECT_EQ(reversing, 0) << "95 degrees: keeps driving forward";
  Wheels w = wheelsFor(t, std::cos(105 * deg), std::sin(105 * deg), 0.0, &reversing);
  EXPECT_EQ(reversing, 1) << "105 degrees: switches to backward";
  EXPECT_LT(w.left + w.right, 0.0);
  wheelsFor(t, std::cos(85 * deg), std::sin(85 * deg), 0.0, &reversing);
  EXPECT_EQ(reversing, 1) << "85 degrees (95 off the back): stays backward";
}

// The laws take the heading as a unit vector; the error they steer by must be the wrapped angle
// between the target and the heading, for headings of any winding (the physics' angles are not wrapped).
TEST(DiffDriveTracking, HeadingErrorFromTheUnitVectorIsTheWrappedAngle) {
  DiffDriveTracking t;
  t.law = DiffDriveLaw::TurnThenDrive;
  t.max_wheel_speed_m_per_s = 1e9;  // no scaling: the turn rate is gain * error
  for (const double heading : {0.0, 1.0, -2.5, 3.1, 7.0, -9.5, 40.0})
    for (const double direction : {0.3, -1.2, 2.9, -3.0}) {
      const double vx = 0.1 * std::cos(direction), vy = 0.1 * std::sin(direction);
      const double expected_error = std::remainder(direction - heading, 2.0 * kPi);
      signed char reversing = 0;
      double w[2];
      wheelSpeedsFor(t, vx, vy, std::cos(heading), std::sin(heading), reversing, w);
      EXPECT_NEAR((w[1] - w[0]) / t.track_m, t.heading_gain_per_s * expected_error, 1e-9)
          << "heading " << heading << ", target direction " << direction;
    }
}

TEST(DiffDriveTracking, KilobotTurnsInPlaceThenDrivesAtItsFixedSpeed) {
  DiffDriveTracking t;
  t.law = DiffDriveLaw::Kilobot;
  Wheels w = wheelsFor(t, 0.0, -0.3, 0.0);  // 90 degrees to the right
  EXPECT_NEAR(w.left, 0.5 * t.track_m * 2.0, 1e-12);
  EXPECT_NEAR(w.right, -0.5 * t.track_m * 2.0, 1e-12);
  w = wheelsFor(t, 0.3, 0.05, 0.0);  // 0.17 rad: aligned
  EXPECT_DOUBLE_EQ(w.left, 0.01);
  EXPECT_DOUBLE_EQ(w.right, 0.01);
}

TEST(DiffDriveTracking, DeadbandAndWheelSpeedLimit) {
  DiffDriveTracking t;
  Wheels w = wheelsFor(t, 0.0005, 0.0, 1.0);
  EXPECT_EQ(w.left, 0.0);
  EXPECT_EQ(w.right, 0.0);
  double out[2];
  signed char reversing = 0;
  EXPECT_TRUE(wheelSpeedsFor(t, 0.6, 0.3, 0.0, reversing, out));  // left 0.6 - 0.3, right 0.6 + 0.3 -> scaled
  EXPECT_NEAR(out[1], 0.5, 1e-12);
  EXPECT_NEAR(out[0] / out[1], 0.3 / 0.9, 1e-12);
}

TEST(DiffDriveTracking, BulkMatchesOneRobotAndSkipsFrozen) {
  DiffDriveTracking t;
  t.law = DiffDriveLaw::TurnThenDrive;
  PointArray v(3, 2), wheels(3, 2);
  v << 0.1, 0.0, 0.0, 0.2, 0.9, 0.1;
  PointArray headings(3, 2);  // unit vectors of 0, 0.3 and 0 rad
  headings << 1.0, 0.0, std::cos(0.3), std::sin(0.3), 1.0, 0.0;
  std::vector<char> skip{0, 1, 0};
  DiffDriveTrackerState state;
  const int limited = computeWheelSpeeds(t, v, headings, &skip, state, wheels);
  EXPECT_EQ(limited, 1);
  EXPECT_EQ(wheels(1, 0), 0.0);
  const Wheels w0 = wheelsFor(t, 0.1, 0.0, 0.0);
  EXPECT_EQ(wheels(0, 0), w0.left);
  EXPECT_EQ(wheels(0, 1), w0.right);
  PointArray wrong(2, 2);
  EXPECT_THROW(computeWheelSpeeds(t, v, headings, nullptr, state, wrong), ContractError);
}

TEST(DiffDriveTracking, MeanHeadingError) {
  PointArray v(3, 2);
  v << 1.0, 0.0, 0.0, 1.0, 0.0, 0.0;  // the third is below the deadband
  ScalarArray headings(3);
  headings << 0.5, 0.0, 2.0;
  EXPECT_NEAR(meanHeadingError(v, headings, 1e-3), 0.5 * (0.5 + kPi / 2), 1e-12);
}

TEST(DiffDriveTracking, ValidationNamesTheParameter) {
  DiffDriveTracking t;
  t.offset_m = 0.0;
  try {
    validateTracking(t);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("offset = 0"), std::string::npos) << e.what();
  }
  t = DiffDriveTracking{};
  t.kilobot_tolerance_rad = 4.0;
  EXPECT_THROW(validateTracking(t), InputError);
  t = DiffDriveTracking{};
  t.track_m = std::nan("");
  EXPECT_THROW(validateTracking(t), InputError);
  EXPECT_NO_THROW(validateTracking(DiffDriveTracking{}));
}

}  // namespace
}  // namespace swarm::control

// Differential-drive disc robots in Box2D: bodies that rotate, each driven by two wheels on an axle
// (docs/engine.md, "Differential drive"). Every value is in scenario units; Box2D stays inside.
#pragma once

#include <swarm/engine/world.hpp>

#include <cstdint>
#include <memory>

namespace swarm::engine {

// The wheel model, the same for every robot. Each wheel is a speed servo: its force along the
// heading, at the wheel's contact point, is (m / 2) * wheel_gain * (commanded + noise - contact
// point's forward speed), saturated at (m / 2) * max_accel. Sideways, each wheel's friction cancels
// the contact point's lateral velocity, up to max_lateral_force_N per wheel.
struct WheelModel {
  double track_m = 0.008;             // distance between the two wheels; at most the robot's diameter
  double wheel_gain_per_s = 20.0;     // wheel speed servo bandwidth (forward mode), as box2d's kp
  double max_accel_m_per_s2 = 50.0;   // per-wheel force limit / (m / 2) (inf allowed)
  double max_lateral_force_N = 0.25;  // per wheel (inf allowed: no sideways slip at all)
  double substep_s = 0.005;           // the physics substep the noise is calibrated for
};

// The per-wheel speed noise std (m/s, white per substep) that makes a free robot holding still
// diffuse with MSD = 4 sigma t, for the wheel servo and semi-implicit Euler (docs/engine.md). The
// forward mode must diffuse twice as fast as a holonomic axis (a non-holonomic robot moves along
// one axis only), while the same noise also turns the robot, which shortens its forward runs: the
// calibration sums both exactly for the linearised discrete loop. Throws InputError when sigma is
// beyond what any noise reaches in that model.
double wheelNoiseStd(double sigma_m2_per_s, const WheelModel& wheels, double radius_m);
// The linearised loop's long-run 2-D MSD per substep (m^2) for a per-wheel noise variance (m^2/s^2):
// what wheelNoiseStd inverts (exposed for tests and docs).
double wheelNoiseMsdPerSubstep(double wheel_noise_variance, const WheelModel& wheels, double radius_m);
// The same loop's heading change per substep from that noise, std (rad). The calibration holds
// (measured within 10%) while it is below about 0.7 rad; beyond, Box2D's per-step rotation and
// translation clamps take over (docs/engine.md).
double wheelNoiseTurnPerSubstep(double wheel_noise_variance, const WheelModel& wheels, double radius_m);
inline constexpr double kWheelNoiseCalibratedTurnRad = 0.7;

// Throws InputError naming the field: non-finite or non-positive values, a track wider than a
// robot's diameter, a wheel servo that overshoots at the substep (gain * h * max(1, track^2 /
// (2 r^2)) must be < 1: the forward and the turning mode).
void validateWheelModel(const WheelModel& wheels, const WorldDescription& description);

class DiffDriveWorld {
 public:
  // Validates the description, wheel model and positions (InputError); headings N (rad).
  DiffDriveWorld(const WorldDescription& description, const WheelModel& wheels, const PointArray& initial_positions_m,
                 const ScalarArray& initial_headings_rad, std::uint64_t noise_seed);
  ~DiffDriveWorld();
  DiffDriveWorld(const DiffDriveWorld&) = delete;
  DiffDriveWorld& operator=(const DiffDriveWorld&) = delete;

  int robotCount() const;
  // Advances substeps steps of wheels.substep_s with the wheel speeds (N x 2: left, right; m/s)
  // held; noise is drawn per wheel, per substep (robot order, left then right).
  void step(const PointArray& wheel_speeds_m_per_s, int substeps);

  const PointArray& positions() const;          // m
  const PointArray& velocities() const;         // m/s
  const ScalarArray& headings() const;          // rad, in (-pi, pi]
  const PointArray& headingDirections() const;  // N x 2: (cos, sin) of the headings
  const ScalarArray& angularVelocities() const; // rad/s
  const PointArray& wheelForces() const;        // N x 2: the two wheels' drive force summed, world frame, N
  // Robots whose lateral friction saturated (they slid sideways) in the last substep.
  int slidingCount() const;
  const ContactStats& contacts() const;
  double box2dStepSeconds() const;
  double noiseStd(int index) const;  // m/s per wheel

  void freezeRobot(int index);
  bool isFrozen(int index) const;
  double maxSafeSpeed() const;  // as World::maxSafeSpeed at wheels.substep_s

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace swarm::engine

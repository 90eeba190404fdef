// Tracking laws of a differential-drive robot: a velocity target (the field sampled at the robot)
// and the robot's heading -> the two wheels' rim speeds. Pure functions of their inputs plus explicit
// state (the reversing flag of turn-then-drive), run at the physics substep rate by the diff-drive
// plant. Wheel speeds are (left, right) in m/s; heading counter-clockwise from +x; the left wheel is
// at +track/2 along the robot's left normal, so (right - left) / track is the turn rate.
#pragma once

#include <swarm/common/types.hpp>

#include <vector>

namespace swarm::control {

enum class DiffDriveLaw {
  Offset,         // (a) feedback linearisation of a point offset_m ahead of the axle
  TurnThenDrive,  // (b) turn toward the target at heading_gain, drive with |v| cos+(error)
  Kilobot,        // turn in place at a fixed rate until aligned, then drive at a fixed speed
};

struct DiffDriveTracking {
  DiffDriveLaw law = DiffDriveLaw::Offset;
  double track_m = 0.008;                  // distance between the wheels
  double max_wheel_speed_m_per_s = 0.5;    // both wheels scaled down together above it (ratio kept)
  double deadband_m_per_s = 1e-3;          // targets slower than this: both wheels 0 (no heading to chase)
  double offset_m = 0.004;                 // (a): the tracked point, ahead of the axle, > 0
  double heading_gain_per_s = 20.0;        // (b): turn rate = gain * heading error
  bool allow_reverse = false;              // (b): drive backwards when the target is behind
  double kilobot_speed_m_per_s = 0.01;     // Kilobot: forward speed when aligned
  double kilobot_turn_rate_rad_per_s = 2;  // Kilobot: turn-in-place rate
  double kilobot_tolerance_rad = 0.3;      // Kilobot: aligned when |heading error| <= this
};

// Per-robot explicit state: which way turn-then-drive with reversing drives (hysteresis: the
// direction flips only when the target is more than 100 degrees off the current one, so a target
// near the side does not chatter between forward and backward).
struct DiffDriveTrackerState {
  std::vector<signed char> reversing;  // 1: driving backwards (allow_reverse only)
  void reset(int robots) { reversing.assign(static_cast<std::size_t>(robots), 0); }
};

// Angle wrapped into (-pi, pi].
double wrapAngle(double angle_rad);

// One robot: writes (left, right) wheel speeds into wheels_m_per_s; reversing is its state. The
// heading is given as its unit vector (cos, sin), as the physics keeps it: the laws need no angle.
// Returns true when the wheel speed limit bound.
bool wheelSpeedsFor(const DiffDriveTracking& tracking, double vx_m_per_s, double vy_m_per_s, double heading_cos,
                    double heading_sin, signed char& reversing, double* wheels_m_per_s);
// The same with the heading as an angle (rad).
bool wheelSpeedsFor(const DiffDriveTracking& tracking, double vx_m_per_s, double vy_m_per_s, double heading_rad,
                    signed char& reversing, double* wheels_m_per_s);

// Every robot (v_ref N x 2, heading unit vectors N x 2, wheels_out N x 2). skip (may be null) marks
// robots whose wheels are set to 0 (frozen). Returns how many robots the wheel speed limit bound.
// Allocates nothing.
int computeWheelSpeeds(const DiffDriveTracking& tracking, const PointArray& v_ref_m_per_s, const PointArray& heading_directions,
                       const std::vector<char>* skip, DiffDriveTrackerState& state, PointArray& wheels_out_m_per_s);

// Mean |heading - direction of the target| over the robots whose target is faster than the deadband
// (0 when none is), in rad: how well the headings follow the field.
double meanHeadingError(const PointArray& v_ref_m_per_s, const ScalarArray& headings_rad, double deadband_m_per_s);

// Throws InputError naming the parameter for non-finite or out-of-range values.
void validateTracking(const DiffDriveTracking& tracking);

}  // namespace swarm::control

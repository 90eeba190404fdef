#include <swarm/control/diff_drive_tracking.hpp>

#include <swarm/common/format.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

namespace swarm::control {
namespace {

constexpr double kPi = std::numbers::pi;
// Turn-then-drive with reversing flips direction only past this error (hysteresis around 90 degrees).
constexpr double kReverseSwitchRad = 100.0 * kPi / 180.0;

void requirePositive(const char* name, const char* unit, double value, bool allow_inf = false) {
  if (std::isnan(value) || value <= 0.0 || (!allow_inf && std::isinf(value)))
    throw InputError(std::string(name) + " = " + formatNumber(value) + " " + unit + ": must be " +
                     (allow_inf ? "> 0 (inf allowed)" : "finite and > 0"));
}

}  // namespace

double wrapAngle(double angle_rad) {
  double a = std::remainder(angle_rad, 2.0 * kPi);  // [-pi, pi]
  if (a <= -kPi) a += 2.0 * kPi;
  return a;
}

bool wheelSpeedsFor(const DiffDriveTracking& t, double vx, double vy, double heading_rad, signed char& reversing,
                    double* wheels) {
  return wheelSpeedsFor(t, vx, vy, std::cos(heading_rad), std::sin(heading_rad), reversing, wheels);
}

bool wheelSpeedsFor(const DiffDriveTracking& t, double vx, double vy, double c, double s, signed char& reversing,
                    double* wheels) {
  const double speed = std::sqrt(vx * vx + vy * vy);  // not hypot: speeds never overflow, and it is per robot and substep
  if (!(speed >= t.deadband_m_per_s) || speed == 0.0) {  // no direction worth turning for
    wheels[0] = wheels[1] = 0.0;
    return false;
  }
  double forward = 0.0, turn = 0.0;  // m/s along the heading, rad/s counter-clockwise
  switch (t.law) {
    case DiffDriveLaw::Offset: {
      // The point P = x + d f moves with dP/dt = u f + d w n: choosing u = v.f, w = v.n / d makes dP/dt = v.
      forward = vx * c + vy * s;
      const double lateral = -vx * s + vy * c;
      turn = lateral / t.offset_m;
      if (forward < 0.0 && !t.allow_reverse) {
        // Target behind: turn toward it at the law's largest rate instead of backing up (at exactly
        // behind, lateral = 0 would otherwise leave the robot reversing for ever).
        forward = 0.0;
        turn = (lateral >= 0.0 ? 1.0 : -1.0) * speed / t.offset_m;
      }
      break;
    }
    case DiffDriveLaw::TurnThenDrive: {
      double error = std::atan2(c * vy - s * vx, c * vx + s * vy);  // target direction - heading, (-pi, pi]
      if (t.allow_reverse) {
        const double back_error = wrapAngle(error - kPi);
        if (reversing == 0 && std::abs(error) > kReverseSwitchRad) reversing = 1;
        else if (reversing != 0 && std::abs(back_error) > kReverseSwitchRad) reversing = 0;
        if (reversing != 0) error = back_error;
      } else {
        reversing = 0;
      }
      forward = (reversing != 0 ? -speed : speed) * std::max(0.0, std::cos(error));
      turn = t.heading_gain_per_s * error;
      break;
    }
    case DiffDriveLaw::Kilobot: {
      const double error = std::atan2(c * vy - s * vx, c * vx + s * vy);
      if (std::abs(error) > t.kilobot_tolerance_rad) {
        turn = (error >= 0.0 ? 1.0 : -1.0) * t.kilobot_turn_rate_rad_per_s;  // in place
      } else {
        forward = t.kilobot_speed_m_per_s;
      }
      break;
    }
  }
  double left = forward - 0.5 * t.track_m * turn;
  double right = forward + 0.5 * t.track_m * turn;
  const double largest = std::max(std::abs(left), std::abs(right));
  const bool limited = largest > t.max_wheel_speed_m_per_s;
  if (limited) {  // both together: the turn radius is kept
    const double shrink = t.max_wheel_speed_m_per_s / largest;
    left *= shrink;
    right *= shrink;
  }
  wheels[0] = left;
  wheels[1] = right;
  return limited;
}

int computeWheelSpeeds(const DiffDriveTracking& tracking, const PointArray& v_ref, const PointArray& headings,
                       const std::vector<char>* skip, DiffDriveTrackerState& state, PointArray& wheels_out) {
  const Eigen::Index n = v_ref.rows();
  if (headings.rows() != n || wheels_out.rows() != n || (skip != nullptr && static_cast<Eigen::Index>(skip->size()) != n))
    throw ContractError("computeWheelSpeeds: " + std::to_string(n) + " targets, " + std::to_string(headings.rows()) +
                        " headings, " + std::to_string(wheels_out.rows()) + " outputs");
  if (static_cast<Eigen::Index>(state.reversing.size()) != n) state.reset(static_cast<int>(n));
  int limited = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (skip != nullptr && (*skip)[static_cast<std::size_t>(i)] != 0) {
      wheels_out.row(i).setZero();
      continue;
    }
    limited += wheelSpeedsFor(tracking, v_ref(i, 0), v_ref(i, 1), headings(i, 0), headings(i, 1),
                              state.reversing[static_cast<std::size_t>(i)], wheels_out.row(i).data())
                   ? 1
                   : 0;
  }
  return limited;
}

double meanHeadingError(const PointArray& v_ref, const ScalarArray& headings, double deadband_m_per_s) {
  double sum = 0.0;
  int count = 0;
  for (Eigen::Index i = 0; i < v_ref.rows(); ++i) {
    const double speed = std::hypot(v_ref(i, 0), v_ref(i, 1));
    if (speed == 0.0 || speed < deadband_m_per_s) continue;
    sum += std::abs(wrapAngle(std::atan2(v_ref(i, 1), v_ref(i, 0)) - headings(i)));
    ++count;
  }
  return count > 0 ? sum / count : 0.0;
}

void validateTracking(const DiffDriveTracking& t) {
  requirePositive("track", "m", t.track_m);
  requirePositive("max-wheel-speed", "m/s", t.max_wheel_speed_m_per_s, true);
  if (!std::isfinite(t.deadband_m_per_s) || t.deadband_m_per_s < 0.0)
    throw InputError("deadband = " + formatNumber(t.deadband_m_per_s) + " m/s: must be finite and >= 0");
  requirePositive("offset", "m", t.offset_m);
  requirePositive("heading-gain", "1/s", t.heading_gain_per_s);
  requirePositive("kilobot-speed", "m/s", t.kilobot_speed_m_per_s);
  requirePositive("kilobot-turn-rate", "rad/s", t.kilobot_turn_rate_rad_per_s);
  if (!(t.kilobot_tolerance_rad > 0.0 && t.kilobot_tolerance_rad < kPi))
    throw InputError("kilobot-tolerance = " + formatNumber(t.kilobot_tolerance_rad) + " rad: must be in (0, pi)");
}

}  // namespace swarm::control

#include "box2d_bodies.hpp"
#include "internal.hpp"

#include <swarm/common/clamp_length.hpp>
#include <swarm/engine/diff_drive_world.hpp>
#include <swarm/engine/placement.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

namespace swarm::engine {
namespace {

// Turning-mode pole of the wheel servo: the wheels' force difference turns the disc (I = m r^2 / 2)
// with bandwidth gain * track^2 / (2 r^2).
double turnGainFactor(const WheelModel& wheels, double radius_m) {
  return wheels.track_m * wheels.track_m / (2.0 * radius_m * radius_m);
}

void requirePositive(const std::string& name, const char* unit, double value, bool allow_inf) {
  if (std::isnan(value) || value <= 0.0 || (!allow_inf && std::isinf(value)))
    throw InputError(name + " = " + formatNumber(value) + " " + unit + ": must be " +
                     (allow_inf ? "> 0 (inf allowed)" : "finite and > 0"));
}

}  // namespace

void validateWheelModel(const WheelModel& w, const WorldDescription& description) {
  requirePositive("wheels.track_m", "m", w.track_m, false);
  requirePositive("wheels.wheel_gain_per_s", "1/s", w.wheel_gain_per_s, false);
  requirePositive("wheels.max_accel_m_per_s2", "m/s^2", w.max_accel_m_per_s2, true);
  requirePositive("wheels.max_lateral_force_N", "N", w.max_lateral_force_N, true);
  requirePositive("wheels.substep_s", "s", w.substep_s, false);
  for (std::size_t i = 0; i < description.robots.size(); ++i) {
    const double r = description.robots[i].radius_m;
    if (w.track_m > 2.0 * r)
      throw InputError("wheels.track_m = " + formatNumber(w.track_m) + " m: the wheels must sit inside the robot (robot " +
                       std::to_string(i) + " has diameter " + formatNumber(2.0 * r) + " m)");
    const double pole = w.wheel_gain_per_s * w.substep_s * std::max(1.0, turnGainFactor(w, r));
    if (pole >= 1.0)
      throw InputError("wheels.wheel_gain_per_s = " + formatNumber(w.wheel_gain_per_s) + " 1/s at substep " +
                       formatNumber(w.substep_s) + " s overshoots (gain * substep * max(1, track^2 / (2 r^2)) = " +
                       formatNumber(pole) + " for robot " + std::to_string(i) +
                       ", must be < 1): lower the gain or raise substeps");
  }
}

// The linearised discrete loop of a free robot whose wheels are commanded 0, per substep h:
//   forward  u[k+1] = rho_u u[k] + a xi[k],       a = gain h,   xi = (noise_l + noise_r) / 2
//   turning  w[k+1] = rho_w w[k] + a_w zeta[k],   a_w = a track^2/(2 r^2), zeta = (noise_r - noise_l) / track
//   moves    x[k+1] = x[k] + h u[k+1] f(theta[k]),  theta[k+1] = theta[k] + h w[k+1]
// xi and zeta are independent (sum and difference of iid wheel noises), so the heading is a Gaussian
// process independent of u and E[f(theta_j) . f(theta_k)] = exp(-Var(theta_j - theta_k) / 2). The
// long-run MSD per substep is h^2 sum_n C_u(n) E cos(dtheta(n)). The sideways friction carries the
// forward speed onto the new heading (DiffDriveWorld::step), so turning does not change u and the
// model holds until Box2D's per-step clamps cut in (docs/engine.md).
double wheelNoiseMsdPerSubstep(double variance, const WheelModel& w, double radius_m) {
  const double h = w.substep_s;
  const double a = w.wheel_gain_per_s * h;
  const double a_w = a * turnGainFactor(w, radius_m);
  const double var_xi = variance / 2.0;
  const double var_zeta = 2.0 * variance / (w.track_m * w.track_m);
  const double rho_w = 1.0 - a_w;
  const double var_w = a_w * a_w * var_zeta / (1.0 - rho_w * rho_w);
  const double rho_u = 1.0 - a;
  const double var_u = a * a * var_xi / (1.0 - rho_u * rho_u);
  double sum = 1.0, rho_n = 1.0, rho_w_n = 1.0;
  for (int n = 1; n < 10000; ++n) {
    rho_n *= rho_u;
    rho_w_n *= rho_w;
    if (rho_n < 1e-16) break;
    // Var(sum of n consecutive w) / Var_w = n + 2 sum_{m=1}^{n-1} (n - m) rho_w^m
    const double one_minus = 1.0 - rho_w;
    const double bracket = n + 2.0 * rho_w * (n * one_minus - 1.0 + rho_w_n) / (one_minus * one_minus);
    sum += 2.0 * rho_n * std::exp(-0.5 * h * h * var_w * bracket);
  }
  return h * h * var_u * sum;
}

double wheelNoiseTurnPerSubstep(double variance, const WheelModel& w, double radius_m) {
  const double a_w = w.wheel_gain_per_s * w.substep_s * turnGainFactor(w, radius_m);
  const double var_zeta = 2.0 * variance / (w.track_m * w.track_m);
  const double rho_w = 1.0 - a_w;
  return w.substep_s * std::sqrt(a_w * a_w * var_zeta / (1.0 - rho_w * rho_w));
}

double wheelNoiseStd(double sigma, const WheelModel& w, double radius_m) {
  if (sigma <= 0.0) return 0.0;
  const double target = 4.0 * sigma * w.substep_s;
  // Without turning the answer is 8 sigma / h (twice a holonomic axis); turning only lowers the
  // MSD, so bracket upward from there, then bisect.
  double lo = 0.0, hi = 8.0 * sigma / w.substep_s;
  int doublings = 0;
  while (wheelNoiseMsdPerSubstep(hi, w, radius_m) < target) {
    lo = hi;
    hi *= 2.0;
    if (++doublings > 60)
      throw InputError("sigma = " + formatNumber(sigma) + " m^2/s: wheel-speed noise cannot make a diff-drive robot of radius " +
                       formatNumber(radius_m) + " m diffuse that fast (it spins instead): raise the wheel gain or the track");
  }
  for (int k = 0; k < 80; ++k) {
    const double mid = 0.5 * (lo + hi);
    (wheelNoiseMsdPerSubstep(mid, w, radius_m) < target ? lo : hi) = mid;
  }
  return std::sqrt(0.5 * (lo + hi));
}

struct DiffDriveWorld::Impl {
  Impl(const WorldDescription& d, const WheelModel& w, std::uint64_t seed)
      : description(d),
        wheels(w),
        frame(d),
        scale(frame.scale),
        world(b2Vec2(0.0f, 0.0f)),
        rng(seed) {}

  void copyOut();

  WorldDescription description;
  WheelModel wheels;
  detail::InternalFrame frame;
  double scale;  // Box2D units per metre
  b2World world;
  std::vector<b2Body*> robots;
  std::vector<double> noise_std_m_per_s;  // per wheel, per robot
  std::vector<char> frozen;
  std::vector<b2Rot> heading_before_step;  // per robot, for the sideways friction after the step
  Rng rng;
  PointArray positions_m, velocities_m_per_s, forces_N;
  PointArray heading_directions;  // (cos, sin), from Box2D's rotation: every substep, no trigonometry
  ScalarArray headings_rad, angular_velocities_rad_per_s;
  bool headings_stale = false;  // the angles are wrapped only when asked for
  int sliding = 0;
  ContactStats contacts;
  bool contacts_stale = false;
  double box2d_step_s = 0.0;
};

void DiffDriveWorld::Impl::copyOut() {
  detail::copyBodiesOut(robots, frame, positions_m, velocities_m_per_s);
  for (std::size_t i = 0; i < robots.size(); ++i) {
    const b2Rot& q = robots[i]->GetTransform().q;
    heading_directions(i, 0) = q.c;
    heading_directions(i, 1) = q.s;
    angular_velocities_rad_per_s(i) = robots[i]->GetAngularVelocity();
  }
  contacts_stale = true;
  headings_stale = true;
}

DiffDriveWorld::DiffDriveWorld(const WorldDescription& description, const WheelModel& wheels,
                               const PointArray& initial_positions_m, const ScalarArray& initial_headings_rad,
                               std::uint64_t noise_seed) {
  checkRobotPositions(description, initial_positions_m);  // validates the description too
  checkBox2dRange(description);
  validateWheelModel(wheels, description);
  const int n = static_cast<int>(description.robots.size());
  if (initial_headings_rad.size() != n)
    throw ContractError("DiffDriveWorld: " + std::to_string(initial_headings_rad.size()) + " headings for " +
                        std::to_string(n) + " robots");
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(initial_headings_rad(i)))
      throw InputError("robot " + std::to_string(i) + " heading = " + formatNumber(initial_headings_rad(i)) +
                       " rad: must be finite");
  impl_ = std::make_unique<Impl>(description, wheels, noise_seed);
  Impl& w = *impl_;
  w.world.SetAllowSleeping(false);
  detail::buildStatics(w.world, description, w.frame);
  w.robots.reserve(n);
  w.noise_std_m_per_s.reserve(n);
  w.frozen.assign(n, 0);
  w.heading_before_step.assign(n, b2Rot(0.0f));
  double calibrated_radius = -1.0, calibrated_std = 0.0;  // one or two robot types: calibrate per radius
  for (int i = 0; i < n; ++i) {
    const RobotBody& body = description.robots[i];
    b2Body* b = detail::createRotatingRobotBody(w.world, body, w.frame.toInternal(initial_positions_m.row(i).transpose()),
                                                static_cast<float>(initial_headings_rad(i)), w.frame);
    w.robots.push_back(b);
    if (body.radius_m != calibrated_radius) {
      calibrated_std = wheelNoiseStd(description.noise.sigma_m2_per_s, wheels, body.radius_m);
      calibrated_radius = body.radius_m;
    }
    w.noise_std_m_per_s.push_back(calibrated_std);
  }
  w.positions_m.setZero(n, 2);
  w.velocities_m_per_s.setZero(n, 2);
  w.forces_N.setZero(n, 2);
  w.headings_rad.setZero(n);
  w.heading_directions.setZero(n, 2);
  w.angular_velocities_rad_per_s.setZero(n);
  w.copyOut();
}

DiffDriveWorld::~DiffDriveWorld() = default;

int DiffDriveWorld::robotCount() const { return static_cast<int>(impl_->robots.size()); }

void DiffDriveWorld::step(const PointArray& wheel_speeds, int substeps) {
  Impl& w = *impl_;
  const int n = robotCount();
  if (wheel_speeds.rows() != n)
    throw ContractError("DiffDriveWorld::step wheel speeds: " + std::to_string(wheel_speeds.rows()) + " rows, need " +
                        std::to_string(n));
  if (substeps < 0) throw ContractError("DiffDriveWorld::step substeps = " + std::to_string(substeps));
  const double s = w.scale, h = w.wheels.substep_s;
  const double half_track = 0.5 * w.wheels.track_m * s;  // internal units
  const double gain = w.wheels.wheel_gain_per_s;
  const bool noisy = w.description.noise.sigma_m2_per_s > 0.0;
  const double largest_impulse = 2.0 * w.wheels.max_lateral_force_N * s * h;  // both wheels, per substep
  for (int sub = 0; sub < substeps; ++sub) {
    for (int i = 0; i < n; ++i) {
      if (w.frozen[i]) continue;
      b2Body* b = w.robots[i];
      const double m = w.description.robots[i].mass_kg;
      const b2Rot& heading = b->GetTransform().q;  // Box2D keeps cos and sin of the angle
      const double c = heading.c, sn = heading.s;
      w.heading_before_step[i] = heading;
      const b2Vec2 v = b->GetLinearVelocity();
      const double omega = b->GetAngularVelocity();
      // Wheel servos: left wheel at +track/2 along the left normal n = (-sin, cos), right at -track/2.
      // The noise is the wheel-speed noise times the servo gain, added after the force limit (as
      // World's actuator noise), so the limit never clips the calibrated diffusion.
      const double forward = v.x * c + v.y * sn;
      const double limit = 0.5 * m * w.wheels.max_accel_m_per_s2 * s;
      double force_l = std::clamp(0.5 * m * gain * (wheel_speeds(i, 0) * s - (forward - omega * half_track)), -limit, limit);
      double force_r = std::clamp(0.5 * m * gain * (wheel_speeds(i, 1) * s - (forward + omega * half_track)), -limit, limit);
      if (noisy) {
        const double noise_N = 0.5 * m * gain * w.noise_std_m_per_s[i] * s;
        force_l += noise_N * w.rng.normal();
        force_r += noise_N * w.rng.normal();
      }
      const b2Vec2 centre = b->GetWorldCenter();
      const b2Vec2 left_point(static_cast<float>(centre.x - sn * half_track), static_cast<float>(centre.y + c * half_track));
      const b2Vec2 right_point(static_cast<float>(centre.x + sn * half_track), static_cast<float>(centre.y - c * half_track));
      b->ApplyForce(b2Vec2(static_cast<float>(c * force_l), static_cast<float>(sn * force_l)), left_point, false);
      b->ApplyForce(b2Vec2(static_cast<float>(c * force_r), static_cast<float>(sn * force_r)), right_point, false);
      w.forces_N(i, 0) = c * (force_l + force_r) / s;
      w.forces_N(i, 1) = sn * (force_l + force_r) / s;
    }
    const auto start = std::chrono::steady_clock::now();
    w.world.Step(static_cast<float>(h), w.description.solver.velocity_iterations, w.description.solver.position_iterations);
    w.box2d_step_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    // Wheels' sideways friction, after the step. The step moved the velocity along the old heading f0;
    // rolling wheels turn it with the body, so the forward speed u = v.f0 is carried onto the new
    // heading f1 (v -> u f1), and what contacts pushed sideways is cancelled. The turning part,
    // m u (f1 - f0), is normal to the step's mid heading: the discrete form of the centripetal friction
    // force, which does no work (cancelling only v.n1 would lose u (1 - cos) of the speed a substep).
    // At the axle points the lateral velocity is the centre's (the turn adds forward speed only), so it
    // is one impulse through the centre, without torque.
    int sliding = 0;
    for (int i = 0; i < n; ++i) {
      if (w.frozen[i]) continue;
      b2Body* b = w.robots[i];
      const b2Rot& f0 = w.heading_before_step[i];
      const b2Rot& f1 = b->GetTransform().q;
      const b2Vec2 v = b->GetLinearVelocity();
      const double m = w.description.robots[i].mass_kg;
      const double u = v.x * f0.c + v.y * f0.s;
      double jx = m * (u * f1.c - v.x), jy = m * (u * f1.s - v.y);
      sliding += clampLength(jx, jy, largest_impulse) ? 1 : 0;
      b->ApplyLinearImpulseToCenter(b2Vec2(static_cast<float>(jx), static_cast<float>(jy)), false);
    }
    w.sliding = sliding;
  }
  w.copyOut();
}

const PointArray& DiffDriveWorld::positions() const { return impl_->positions_m; }
const PointArray& DiffDriveWorld::velocities() const { return impl_->velocities_m_per_s; }
const ScalarArray& DiffDriveWorld::headings() const {
  if (impl_->headings_stale) {
    for (std::size_t i = 0; i < impl_->robots.size(); ++i)
      impl_->headings_rad(static_cast<Eigen::Index>(i)) =
          std::remainder(static_cast<double>(impl_->robots[i]->GetAngle()), 2.0 * std::numbers::pi);
    impl_->headings_stale = false;
  }
  return impl_->headings_rad;
}
const PointArray& DiffDriveWorld::headingDirections() const { return impl_->heading_directions; }
const ScalarArray& DiffDriveWorld::angularVelocities() const { return impl_->angular_velocities_rad_per_s; }
const PointArray& DiffDriveWorld::wheelForces() const { return impl_->forces_N; }
int DiffDriveWorld::slidingCount() const { return impl_->sliding; }
const ContactStats& DiffDriveWorld::contacts() const {
  if (impl_->contacts_stale) {
    impl_->contacts = detail::gatherContacts(impl_->world, impl_->frame);
    impl_->contacts_stale = false;
  }
  return impl_->contacts;
}
double DiffDriveWorld::box2dStepSeconds() const { return impl_->box2d_step_s; }
double DiffDriveWorld::noiseStd(int index) const { return impl_->noise_std_m_per_s.at(static_cast<std::size_t>(index)); }

void DiffDriveWorld::freezeRobot(int index) {
  if (index < 0 || index >= robotCount())
    throw ContractError("DiffDriveWorld::freezeRobot index " + std::to_string(index) + ": need 0 to " +
                        std::to_string(robotCount() - 1));
  if (impl_->frozen[index]) return;
  contacts();  // the stats of the last step, before the body type change destroys its contacts
  impl_->frozen[index] = 1;
  impl_->robots[index]->SetType(b2_staticBody);
  impl_->velocities_m_per_s.row(index).setZero();
  impl_->angular_velocities_rad_per_s(index) = 0.0;
  impl_->forces_N.row(index).setZero();
}

bool DiffDriveWorld::isFrozen(int index) const {
  return index >= 0 && index < robotCount() && impl_->frozen[index] != 0;
}

double DiffDriveWorld::maxSafeSpeed() const { return b2_maxTranslation / (impl_->scale * impl_->wheels.substep_s); }

}  // namespace swarm::engine

// plant double-integrator: point robots with momentum in ideal mode (no size, no collisions, reflecting
// walls), each with a velocity tracker:
//   dV = (u - c V) dt + noise,   u = c v_ref + k (v_ref - V), |u| <= max_accel,   dX = V dt
// stepped at the substep h with semi-implicit Euler. It separates momentum and tracking lag from
// collisions. Noise: a velocity kick per substep and axis of std (k + c) sqrt(2 sigma h). A kick dv
// moves a free robot by h dv sum_j (1 - (k + c) h)^j = dv / (k + c) in total, so the long-run
// displacement variance is 2 sigma h per substep and axis: MSD = 4 sigma t, as the paper's robots.
#include <swarm/common/clamp_length.hpp>
#include <swarm/common/format.hpp>
#include <swarm/common/rng.hpp>
#include <swarm/scenario/registry.hpp>

#include <algorithm>
#include <cmath>
#include <memory>

namespace swarm::scenario {
namespace {

// plant double-integrator's own parameters.
struct DoubleIntegratorParams {
  double damping_per_s = 1.0;         // c
  double gain_per_s = 10.0;           // k
  double max_accel_m_per_s2 = 2.0;    // |u| limit, inf allowed
};

// Folds a coordinate into [0, length] as a mirror, flipping the velocity once per bounce. One
// bounce off either wall as always; farther out (a noise kick larger than the arena) in one step, by
// the parity of the bounces: a bounce at a time took x / (2 length) steps, which a huge noise made a hang.
void reflect(double& x, double& v, double length) {
  if (!std::isfinite(x) || (x >= 0.0 && x <= length)) return;  // non-finite: left for the loop's guard
  if (x < 0.0 && x >= -length) {
    x = -x;
    v = -v;
    return;
  }
  const double period = 2.0 * length;
  if (x > length && x <= period) {
    x = period - x;
    v = -v;
    return;
  }
  const double y = std::clamp(x - std::floor(x / period) * period, 0.0, period);  // x's place in its period
  const bool odd = y > length;  // an odd number of bounces
  x = odd ? period - y : y;
  if (odd) v = -v;
}

void validateDoubleIntegrator(const DoubleIntegratorParams& p, double substep_s) {
  const double pole = (p.gain_per_s + p.damping_per_s) * substep_s;
  if (!(pole < 1.0))
    throw InputError("plant double-integrator: (di-gain + di-damping) * substep = (" + formatDouble(p.gain_per_s) +
                     " + " + formatDouble(p.damping_per_s) + ") 1/s * " + formatDouble(substep_s) + " s = " +
                     formatDouble(pole) + ": must be < 1 (the tracker would overshoot; lower the gains or raise substeps)");
}

// The noise calibration assumes an unclipped tracker. At rest, u = -k V with V an Ornstein-Uhlenbeck
// velocity of variance 2 (k + c) sigma / (2 - (k + c) h) per axis, so |u| is Rayleigh and exceeds
// di-max-accel for a fraction exp(-a^2 / (2 s^2)) of the substeps; clipping weakens the pull back,
// and free robots diffuse faster than sigma (docs/engine.md: 1.04-1.05 x at the defaults). Above
// kMaxClippedFraction that is worth a warning, with the limit that brings it under.
constexpr double kMaxClippedFraction = 1e-3;

void warnAboutClippedNoise(const DoubleIntegratorParams& p, double sigma_m2_per_s, double substep_s,
                           std::vector<std::string>& warnings) {
  const double rate = p.gain_per_s + p.damping_per_s;
  const double spread = p.gain_per_s * std::sqrt(2.0 * rate * sigma_m2_per_s / (2.0 - rate * substep_s));  // per axis
  if (!(spread > 0.0) || std::isinf(p.max_accel_m_per_s2)) return;
  const double clipped = std::exp(-0.5 * p.max_accel_m_per_s2 * p.max_accel_m_per_s2 / (spread * spread));
  if (clipped <= kMaxClippedFraction) return;
  warnings.push_back("plant double-integrator: di-max-accel = " + formatDouble(p.max_accel_m_per_s2) +
                     " m/s^2 clips the tracker's answer to the noise (its spread is " + formatWith("%.3g", spread) +
                     " m/s^2 per axis at sigma = " + formatDouble(sigma_m2_per_s) + " m^2/s) in " +
                     formatWith("%.3g", 100.0 * clipped) + "% of the substeps of a robot at rest: free robots diffuse "
                     "faster than sigma (1.04-1.05 x at the defaults, docs/engine.md); di-max-accel >= " +
                     formatWith("%.3g", spread * std::sqrt(-2.0 * std::log(kMaxClippedFraction))) +
                     " m/s^2 keeps the clipping under 0.1%, or lower sigma or di-gain");
}

class DoubleIntegratorPlant final : public Plant {
 public:
  explicit DoubleIntegratorPlant(const PlantBuildContext& context)
      : params_(context.params<DoubleIntegratorParams>()),
        arena_(context.model.world.arena),
        rng_(context.streamSeed(kActuatorNoiseStream)) {
    const SimulationModel& m = context.model;
    validateDoubleIntegrator(params_, m.substep_s());
    substeps_ = m.substeps;
    h_ = m.substep_s();
    kick_m_per_s_ = (params_.gain_per_s + params_.damping_per_s) * std::sqrt(2.0 * m.sigma_m2_per_s * h_);
    mass_kg_ = m.mass_kg;
    context.initial_state.positions_m = context.start_positions_m;
    frozen_.assign(static_cast<std::size_t>(m.robots), 0);
    if (!m.world.obstacles.empty())
      context.warnings.push_back("plant 'double-integrator' ignores obstacles: point robots pass through them");
  }

  // In place on the state (its velocities are the robots' own, V).
  void step(const PointArray& targets, double /*dt_s*/, SwarmState& state, StageTimer& timer) override {
    PointArray& x = state.positions_m;
    PointArray& v = state.velocities_m_per_s;
    const double c = params_.damping_per_s, k = params_.gain_per_s, a_max = params_.max_accel_m_per_s2;
    int limited = 0;
    for (int sub = 0; sub < substeps_; ++sub) {
      for (Eigen::Index i = 0; i < x.rows(); ++i) {
        if (frozen_[static_cast<std::size_t>(i)] != 0) {  // stopped where it stands
          v.row(i).setZero();
          state.forces_N.row(i).setZero();
          continue;
        }
        double ux = c * targets(i, 0) + k * (targets(i, 0) - v(i, 0));
        double uy = c * targets(i, 1) + k * (targets(i, 1) - v(i, 1));
        limited += clampLength(ux, uy, a_max) ? 1 : 0;
        state.forces_N(i, 0) = mass_kg_(i) * ux;
        state.forces_N(i, 1) = mass_kg_(i) * uy;
        v(i, 0) += h_ * (ux - c * v(i, 0)) + kick_m_per_s_ * rng_.normal();
        v(i, 1) += h_ * (uy - c * v(i, 1)) + kick_m_per_s_ * rng_.normal();
        x(i, 0) += h_ * v(i, 0);
        x(i, 1) += h_ * v(i, 1);
        reflect(x(i, 0), v(i, 0), arena_.width_m);
        reflect(x(i, 1), v(i, 1), arena_.height_m);
      }
    }
    accel_limited_ = static_cast<double>(limited) / (static_cast<double>(substeps_) * static_cast<double>(x.rows()));
    timer.finished(Stage::Physics);
  }

  void freezeRobot(int index) override {
    if (index < 0 || index >= static_cast<int>(frozen_.size()))
      throw ContractError("double-integrator freezeRobot index " + std::to_string(index));
    frozen_[static_cast<std::size_t>(index)] = 1;
  }

  std::vector<std::string> metricColumns() const override { return {"accel_limited"}; }
  void metricValues(double* values) const override { values[0] = accel_limited_; }

 private:
  DoubleIntegratorParams params_;
  engine::Arena arena_;
  Rng rng_;
  ScalarArray mass_kg_;
  std::vector<char> frozen_;
  int substeps_ = 1;
  double h_ = 0.0, kick_m_per_s_ = 0.0, accel_limited_ = 0.0;
};

}  // namespace

void registerDoubleIntegratorPlant(PartRegistry& registry) {
  PlantRegistration r;
  r.name = "double-integrator";
  r.description = "point robots with momentum: dV = (u - c V) dt + noise, velocity tracker u, reflecting walls, "
                  "no collisions";
  r.traits = PlantTraits{false, false, false};
  r.bytes_per_robot = 250.0;
  using P = DoubleIntegratorParams;
  r.params<P>()
      .number("di-damping", "1/s", "velocity damping c (drag per unit mass)", &P::damping_per_s, Range::nonNegative())
      .number("di-gain", "1/s", "velocity tracker gain k", &P::gain_per_s, Range::positive())
      .number("di-max-accel", "m/s^2", "tracker acceleration limit |u|", &P::max_accel_m_per_s2, Range::positive(true));
  r.validate = [](const SectionCheck& check) {
    validateDoubleIntegrator(check.params<P>(), check.model.substep_s());
    warnAboutClippedNoise(check.params<P>(), check.model.sigma_m2_per_s, check.model.substep_s(), check.warnings);
  };
  r.build = [](const PlantBuildContext& context) { return std::make_unique<DoubleIntegratorPlant>(context); };
  registry.add(std::move(r));
}

}  // namespace swarm::scenario

#include <swarm/control/pd_tracker.hpp>

#include <swarm/common/clamp_length.hpp>
#include <swarm/common/format.hpp>
#include <swarm/common/parallel.hpp>

#include <cmath>
#include <complex>
#include <string>

namespace swarm::control {

void computeTrackerForces(const PdGains& gains, const ScalarArray& mass_kg,
                          const ScalarArray& max_force_N, const PointArray& v_ref_m_per_s,
                          const PointArray& v_m_per_s, double substep_s, PdTrackerState& state,
                          PointArray& forces_out) {
  const Eigen::Index n = v_m_per_s.rows();
  if (state.previous_error_m_per_s.rows() != n) state.reset(static_cast<int>(n));
  const double kd_over_h = state.has_previous ? gains.kd / substep_s : 0.0;
  // Robots are independent; fixed chunks (a function of n only) keep it thread-count invariant.
  const int chunks = chunkCount(n, 16384, 64);
  defaultThreadPool().run(chunks, [&](int chunk) {
    const Eigen::Index begin = n * chunk / chunks, end = n * (chunk + 1) / chunks;
    for (Eigen::Index i = begin; i < end; ++i) {
      const double ex = v_ref_m_per_s(i, 0) - v_m_per_s(i, 0);
      const double ey = v_ref_m_per_s(i, 1) - v_m_per_s(i, 1);
      double fx = mass_kg[i] * (gains.kp_per_s * ex + kd_over_h * (ex - state.previous_error_m_per_s(i, 0)));
      double fy = mass_kg[i] * (gains.kp_per_s * ey + kd_over_h * (ey - state.previous_error_m_per_s(i, 1)));
      clampLength(fx, fy, max_force_N[i]);
      forces_out(i, 0) = fx;
      forces_out(i, 1) = fy;
      state.previous_error_m_per_s(i, 0) = ex;
      state.previous_error_m_per_s(i, 1) = ey;
    }
  });
  state.has_previous = true;
}

void validateGains(const PdGains& gains, double substep_s) {
  if (!std::isfinite(gains.kp_per_s) || gains.kp_per_s <= 0.0)
    throw InputError("tracker kp = " + formatNumber(gains.kp_per_s) +
                     " 1/s: must be finite and > 0");
  if (!std::isfinite(gains.kd) || gains.kd < 0.0)
    throw InputError("tracker kd = " + formatNumber(gains.kd) + ": must be finite and >= 0");
  if (!std::isfinite(substep_s) || substep_s <= 0.0)
    throw InputError("physics substep = " + formatNumber(substep_s) + " s: must be > 0");
  // Free robot, constant v_ref, semi-implicit Euler: e[k+1] = (1 - kp h - kd) e[k] + kd e[k-1].
  // Stable iff both roots of z^2 - (1 - kp h - kd) z - kd lie inside the unit circle.
  const double b = 1.0 - gains.kp_per_s * substep_s - gains.kd;
  const std::complex<double> disc = std::sqrt(std::complex<double>(b * b + 4.0 * gains.kd, 0.0));
  const double r1 = std::abs((b + disc) / 2.0);
  const double r2 = std::abs((b - disc) / 2.0);
  if (r1 >= 1.0 || r2 >= 1.0)
    throw InputError("tracker gains kp = " + formatNumber(gains.kp_per_s) + " 1/s, kd = " +
                     formatNumber(gains.kd) + " are unstable at substep " +
                     formatNumber(substep_s) +
                     " s: need kp * substep + 2 kd < 2 and kd < 1 (more substeps or lower gains)");
}

}  // namespace swarm::control

// Per-robot PD velocity tracker, run at the physics substep rate:
//   F = m (kp e + kd de/dt),  e = v_ref - v,  |F| saturated at a per-robot limit.
// Pure function of its inputs plus explicit state (the previous error).
#pragma once

#include <swarm/common/types.hpp>

namespace swarm::control {

struct PdGains {
  double kp_per_s = 20.0;  // proportional gain: 1/s
  double kd = 0.0;         // derivative gain: dimensionless (de/dt is m/s^2)
};

struct PdTrackerState {
  PointArray previous_error_m_per_s;  // N x 2
  bool has_previous = false;          // first call uses de/dt = 0
  void reset(int robots) {
    previous_error_m_per_s.setZero(robots, 2);
    has_previous = false;
  }
};

// forces_out (N x 2, N). max_force_N is per robot (infinity allowed). Allocates nothing.
void computeTrackerForces(const PdGains& gains, const ScalarArray& mass_kg,
                          const ScalarArray& max_force_N, const PointArray& v_ref_m_per_s,
                          const PointArray& v_m_per_s, double substep_s, PdTrackerState& state,
                          PointArray& forces_out);

// Throws InputError for non-finite or negative gains, or a discrete loop that is unstable
// for the given substep (kp * substep_s must keep the error recursion's roots inside the unit circle).
void validateGains(const PdGains& gains, double substep_s);

}  // namespace swarm::control

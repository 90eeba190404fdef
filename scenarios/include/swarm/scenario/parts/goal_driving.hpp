// The motion primitive of the laws that send each robot to a goal point (markov, psg-imc,
// assignment): a proportional approach, v = (goal - x) / tau, which the loop's speed limit turns
// into "straight at the speed limit, slowing over the last tau x v_max". tau is at least the control
// period (then an ideal robot arrives in one period) and, on a tracked plant, well above the
// tracker's time constant (1 / kp = 0.05 s by default), so the outer loop does not ring.
#pragma once

#include <swarm/common/types.hpp>
#include <swarm/scenario/registry.hpp>

#include <vector>

namespace swarm::scenario {

struct GoalDrivingParams {
  double approach_time_s = 0.2;  // tau
};

// Writes v(i) = (goal(i) - x(i)) / approach_time_s for every robot (those not responsive: zero).
void driveToGoals(const PointArray& positions_m, const PointArray& goals_m, double approach_time_s,
                  const std::vector<unsigned char>* responsive, PointArray& velocity_targets_m_per_s);

// Checks approach-time against the control period (InputError naming both).
void checkGoalDriving(const SectionCheck& check);

void registerGoalDrivingSection(PartRegistry& registry);

}  // namespace swarm::scenario

// The goal-point approach shared by markov, psg-imc and assignment.
#include <swarm/scenario/parts/goal_driving.hpp>

#include <swarm/common/parallel.hpp>

namespace swarm::scenario {

void driveToGoals(const PointArray& x, const PointArray& goals, double approach_time_s,
                  const std::vector<unsigned char>* responsive, PointArray& v) {
  const Eigen::Index n = x.rows();
  if (goals.rows() != n || v.rows() != n) throw ContractError("driveToGoals: arrays of different sizes");
  const double gain = 1.0 / approach_time_s;
  const int chunks = chunkCount(n, 16384, 64);
  defaultThreadPool().run(chunks, [&](int chunk) {
    for (Eigen::Index i = n * chunk / chunks; i < n * (chunk + 1) / chunks; ++i) {
      if (responsive && !(*responsive)[static_cast<std::size_t>(i)]) {
        v(i, 0) = v(i, 1) = 0.0;
        continue;
      }
      v(i, 0) = gain * (goals(i, 0) - x(i, 0));
      v(i, 1) = gain * (goals(i, 1) - x(i, 1));
    }
  });
}

void checkGoalDriving(const SectionCheck& check) {
  const double tau = check.params<GoalDrivingParams>().approach_time_s;
  if (tau < check.model.dt_s * (1.0 - 1e-12))
    throw InputError("approach-time = " + formatDouble(tau) + " s: below the control period dt = " +
                     formatDouble(check.model.dt_s) + " s (a robot cannot close on its goal faster than one period); "
                     "use dt or more");
}

void registerGoalDrivingSection(PartRegistry& registry) {
  SectionRegistration section;
  section.heading = "goal driving (controllers markov, psg-imc, assignment)";
  section.params<GoalDrivingParams>().number(
      "approach-time", "s",
      "a robot drives to its goal point at (goal - x) / approach-time, capped by max-speed; at least dt (dt: an "
      "ideal robot arrives in one period), well above the tracker's 1 / kp on tracked plants",
      &GoalDrivingParams::approach_time_s, Range::positive());
  registry.add(std::move(section));
}

}  // namespace swarm::scenario

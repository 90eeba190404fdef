// behaviour failures (scenarios/parts/failures.cpp): a fraction of the robots stops responding at
// fail-time; its parameters, the behaviour (inspected by tests and custom mains) and how the error
// recovers after the failure, the figures of its summary block.
#pragma once

#include <swarm/scenario/parts.hpp>

#include <limits>
#include <optional>
#include <vector>

namespace swarm::scenario {

enum class FailMode { Obstacle, Vanish };  // static and still estimated / static and not estimated
struct FailureParams {
  double fail_fraction = 0.0;  // [0, 1]
  double fail_time_s = 10.0;
  FailMode fail_mode = FailMode::Obstacle;
};

class FailureBehaviour : public Behaviour {
 public:
  FailureBehaviour(const FailureParams& params, std::vector<int> failing_robots, int robots);
  void afterPhysics(BehaviourContext& context) override;
  void afterControl(BehaviourContext& context) override;
  void writeSummary(JsonObject& summary, const RunHistory& history) const override;
  // vanish: robots_in_estimate, the robots the estimate counts (0: p_hat is the uniform placeholder).
  std::vector<std::string> metricColumns() const override;
  void metricValues(double* one_per_column) const override;

  const std::vector<int>& failingRobots() const { return failing_; }  // ascending indices
  bool happened() const { return happened_; }
  int countedInEstimate() const { return counted_; }  // robots the estimate counts

 private:
  FailureParams params_;
  std::vector<int> failing_;
  bool happened_ = false;
  int counted_ = 0;
};


// How the error recovers from a failure at fail_time_s, from sampled (t, l2_error).
struct RecoveryReport {
  double l2_before = 0.0;       // last sample before fail_time
  // Largest sample at or after fail_time, and its time; NaN (null in JSON) when there is none.
  double l2_peak_after = std::numeric_limits<double>::quiet_NaN();
  double l2_final = 0.0;        // last sample
  double peak_time_s = std::numeric_limits<double>::quiet_NaN();
  std::optional<double> recovery_time_s;  // from fail_time to the first sample after the peak
                                          // within factor * l2_before; 0 if the error never left
                                          // that band, empty if it never came back
};
RecoveryReport measureRecovery(const std::vector<double>& times_s, const std::vector<double>& l2_error,
                               double fail_time_s, double factor = 1.2);

}  // namespace swarm::scenario

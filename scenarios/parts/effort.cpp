// behaviour effort, always on: what the law asked of the actuators, per robot and averaged over the
// swarm, from the velocity targets each period followed (after the speed limit and failures):
//   path_length_m     the commanded distance, sum |v_target| dt
//   effort_m2_per_s   the integrated squared speed, sum |v_target|^2 dt
// Commanded, not realised: the actuator noise is the plant's, the same for every law, and a Brownian
// path's length would grow with 1 / sqrt(dt). (A sensor-only law that random-walks pays for its walk.)
#include <swarm/scenario/outputs.hpp>
#include <swarm/scenario/registry.hpp>
#include <swarm/scenario/simulation.hpp>

#include <cmath>
#include <memory>

namespace swarm::scenario {
namespace {

class EffortMeter final : public Behaviour {
 public:
  void afterPhysics(BehaviourContext& context) override {
    const SimulationState& s = context.state;
    if (s.steps == 0) return;  // the call at t = 0: nothing followed yet
    const PointArray& v = s.velocity_targets_m_per_s;
    const Eigen::Index n = v.rows();
    if (n == 0) return;
    double length = 0.0, squared = 0.0;
    for (Eigen::Index i = 0; i < n; ++i) {
      const double v2 = v(i, 0) * v(i, 0) + v(i, 1) * v(i, 1);
      length += std::sqrt(v2);
      squared += v2;
    }
    const double per_robot = context.model.dt_s / static_cast<double>(n);
    path_length_m_ += length * per_robot;
    effort_m2_per_s_ += squared * per_robot;
  }
  std::vector<std::string> metricColumns() const override { return {"path_length_m", "effort_m2_per_s"}; }
  void metricValues(double* values) const override {
    values[0] = path_length_m_;
    values[1] = effort_m2_per_s_;
  }
  void writeSummary(JsonObject& summary, const RunHistory&) const override {
    JsonObject e;
    e.add("path_length_mean_m", path_length_m_)
        .add("integrated_speed_squared_mean_m2_per_s", effort_m2_per_s_)
        .add("from", "commanded velocity targets");
    summary.add("effort", e);
  }

 private:
  double path_length_m_ = 0.0, effort_m2_per_s_ = 0.0;
};

}  // namespace

void registerEffortMeter(PartRegistry& registry) {
  BehaviourRegistration r;
  r.name = "effort";
  r.description = "the commanded path length and integrated squared speed per robot (always on)";
  r.enabled = [](const PartBuildContext&) { return true; };
  r.build = [](const PartBuildContext&) { return std::make_unique<EffortMeter>(); };
  registry.add(std::move(r));
}

}  // namespace swarm::scenario

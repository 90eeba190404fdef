// behaviour failures: a seeded random fraction of the robots stops responding at fail-time. They
// freeze where they stand (a static obstacle for bodies) and, in vanish mode, leave the estimate.
#include <swarm/common/format.hpp>
#include <swarm/scenario/outputs.hpp>
#include <swarm/scenario/parts/failures.hpp>
#include <swarm/scenario/registry.hpp>
#include <swarm/scenario/simulation.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numeric>

namespace swarm::scenario {
namespace {

constexpr std::uint64_t kFailureStream = 0x6661696cull;

int failingCount(const FailureParams& p, int robots) { return static_cast<int>(std::floor(p.fail_fraction * robots + 0.5)); }

// A seeded random subset of count indices of n, ascending, independent of every other stream.
std::vector<int> chooseFailingRobots(int n, int count, std::uint64_t seed) {
  std::vector<int> order(static_cast<std::size_t>(n));
  std::iota(order.begin(), order.end(), 0);
  Rng rng(seed);
  for (int i = 0; i < count; ++i) {  // partial Fisher-Yates
    const int j = i + std::min(n - i - 1, static_cast<int>(rng.uniform() * (n - i)));
    std::swap(order[static_cast<std::size_t>(i)], order[static_cast<std::size_t>(j)]);
  }
  std::vector<int> failing(order.begin(), order.begin() + count);
  std::sort(failing.begin(), failing.end());
  return failing;
}

}  // namespace

FailureBehaviour::FailureBehaviour(const FailureParams& params, std::vector<int> failing_robots, int robots)
    : params_(params), failing_(std::move(failing_robots)), counted_(robots) {}

std::vector<std::string> FailureBehaviour::metricColumns() const {
  if (params_.fail_mode == FailMode::Vanish) return {"robots_in_estimate"};
  return {};
}

void FailureBehaviour::metricValues(double* values) const {
  if (params_.fail_mode == FailMode::Vanish) values[0] = counted_;
}

void FailureBehaviour::afterPhysics(BehaviourContext& context) {
  SimulationState& s = context.state;
  if (failing_.empty()) return;  // a fraction that rounds to no robot (named in a warning)
  if (happened_ || s.time_s + 1e-9 * context.model.dt_s < params_.fail_time_s) return;
  const bool vanish = params_.fail_mode == FailMode::Vanish;
  for (const int i : failing_) {
    context.plant.freezeRobot(i);
    s.responsive[static_cast<std::size_t>(i)] = 0;
    s.velocities_m_per_s.row(i).setZero();
    if (vanish) s.counted[static_cast<std::size_t>(i)] = 0;
  }
  if (vanish) {
    s.all_counted = false;
    counted_ -= static_cast<int>(failing_.size());
  }
  happened_ = true;
}

void FailureBehaviour::afterControl(BehaviourContext& context) {
  if (!happened_) return;
  SimulationState& s = context.state;
  // They do not respond: their targets are zero, and one the limiter cut no longer counts as limited.
  const double limited_speed = context.model.speed_limit_m_per_s * (1.0 - 1e-12);
  for (const int i : failing_) {
    if (s.velocity_targets_m_per_s.row(i).norm() >= limited_speed && s.limited_count > 0) --s.limited_count;
    s.velocity_targets_m_per_s.row(i).setZero();
  }
}

RecoveryReport measureRecovery(const std::vector<double>& t, const std::vector<double>& e, double fail_time_s,
                               double factor) {
  RecoveryReport report;
  if (t.empty()) return report;
  const double eps = 1e-9;
  std::size_t first_after = 0;
  while (first_after < t.size() && t[first_after] < fail_time_s - eps) ++first_after;
  report.l2_before = first_after > 0 ? e[first_after - 1] : e.front();
  report.l2_final = e.back();
  std::size_t peak = first_after;
  for (std::size_t k = first_after; k < t.size(); ++k)
    if (e[k] > e[peak]) peak = k;
  if (peak >= t.size()) return report;  // no sample after the failure
  report.l2_peak_after = e[peak];
  report.peak_time_s = t[peak];
  if (report.l2_peak_after <= factor * report.l2_before) {
    report.recovery_time_s = 0.0;  // never left the band
    return report;
  }
  for (std::size_t k = peak; k < t.size(); ++k)
    if (e[k] <= factor * report.l2_before) {
      report.recovery_time_s = t[k] - fail_time_s;
      break;
    }
  return report;
}

void FailureBehaviour::writeSummary(JsonObject& summary, const RunHistory& history) const {
  RecoveryReport r = measureRecovery(history.times_s, history.l2_error, params_.fail_time_s);
  if (!happened_) {  // nothing failed within the run: there is no peak after a failure to report
    const double none = std::numeric_limits<double>::quiet_NaN();
    r.l2_peak_after = r.peak_time_s = none;
    r.recovery_time_s.reset();
  }
  JsonObject failure;
  failure.add("failed_robots", static_cast<int>(failing_.size()))
      .add("fail_time_s", params_.fail_time_s)
      .add("fail_mode", params_.fail_mode == FailMode::Vanish ? "vanish" : "obstacle")
      .add("happened", happened_)
      .add("active_in_estimate", counted_)
      .add("estimate_without_robots", happened_ && counted_ == 0)
      .add("l2_error_before", r.l2_before)
      .add("l2_error_peak_after", r.l2_peak_after)
      .add("peak_time_s", r.peak_time_s)
      .add("l2_error_final", r.l2_final);
  if (r.recovery_time_s) failure.add("recovery_time_s", *r.recovery_time_s);
  else failure.addRaw("recovery_time_s", "null");
  summary.add("failure", failure);
}

void registerFailures(PartRegistry& registry) {
  BehaviourRegistration r;
  r.name = "failures";
  r.description = "a fraction of the robots stops responding at fail-time (on when fail-fraction > 0)";
  using P = FailureParams;
  r.params<P>()
      .number("fail-fraction", "", "fraction of robots that stop responding at fail-time", &P::fail_fraction,
              Range::between(0, 1))
      .number("fail-time", "s", "time at which the failing robots stop", &P::fail_time_s, Range::nonNegative())
      .option("fail-mode",
              "obstacle: failed robots become static and still count in the estimate; vanish: static and "
              "left out of the estimate",
              &P::fail_mode, "mode", {{"obstacle", FailMode::Obstacle}, {"vanish", FailMode::Vanish}});
  r.validate = [](const SectionCheck& check) {
    const P& p = check.params<P>();
    const int robots = check.model.robots;
    if (p.fail_fraction > 0.0 && failingCount(p, robots) == 0)
      check.warnings.push_back("fail-fraction = " + formatDouble(p.fail_fraction) + " of " + std::to_string(robots) +
                               " robots rounds to 0 robots (round(N x fraction)): no robot fails; one robot needs at "
                               "least " + formatNumber(0.5 / robots) + "; the summary's failure block says so");
    if (const std::string late = offControlPeriod("fail-time", p.fail_time_s, check.model.dt_s);
        p.fail_fraction > 0.0 && !late.empty())
      check.warnings.push_back(late + "; the summary's fail_time_s is the time asked for");
    if (p.fail_fraction > 0.0 && p.fail_time_s >= check.model.duration_s)
      check.warnings.push_back("fail-time = " + formatDouble(p.fail_time_s) +
                               " s is not before the end of the run (duration = " + formatDouble(check.model.duration_s) +
                               " s): no robot fails");
  };
  // On whenever asked for, also when the fraction rounds to no robot: the summary then says 0 failed.
  r.enabled = [](const PartBuildContext& context) { return context.params<P>().fail_fraction > 0.0; };
  r.build = [](const PartBuildContext& context) {
    const P& p = context.params<P>();
    const int n = context.model.robots;
    return std::make_unique<FailureBehaviour>(
        p, chooseFailingRobots(n, failingCount(p, n), context.streamSeed(kFailureStream)), n);
  };
  registry.add(std::move(r));
}

}  // namespace swarm::scenario

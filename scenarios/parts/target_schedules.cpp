// The target schedules: p_star(t) as a relay of targets with switch times (jumping, or interpolated
// between them), as a blob circling the arena, or fixed. The first whose parameters are set applies
// (relay, moving-blob, static).
#include <swarm/control/packing.hpp>
#include <swarm/control/target.hpp>
#include <swarm/scenario/builtin_parts.hpp>
#include <swarm/scenario/outputs.hpp>
#include <swarm/scenario/registry.hpp>
#include <swarm/scenario/simulation.hpp>

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>

namespace swarm::scenario {
namespace {

control::TargetOptions targetOptions(const ScenarioConfig& c, std::vector<std::string>* warnings = nullptr) {
  control::TargetOptions options;
  options.smoothing_m = c.target_smoothing_m;
  options.floor_fraction = c.target_floor;
  options.warnings = warnings;
  return options;
}

// target static: the fixed `target` spec.
class StaticTarget final : public TargetSchedule {
 public:
  explicit StaticTarget(const PartBuildContext& context)
      : target_(control::makeTargetDensity(context.config.target, context.model.grid, context.model.obstacle_mask,
                                           targetOptions(context.config, &context.warnings))) {}
  const GridField& initialTarget() const override { return target_; }
  void capAt(double /*cap_per_m2*/) override {}  // the model's capped p_star is the state's from t = 0
  void update(double /*time_s*/, GridField& /*p_star*/) override {}

 private:
  GridField target_;
};

// target relay: every target precomputed. Switched when time reaches its start; or, interpolated,
// blended into the preallocated p_star every period between the targets on either side of the time
// (a convex combination of densities of mass 1, floored and capped alike, is one too).
class RelayTarget final : public TargetSchedule {
 public:
  explicit RelayTarget(const PartBuildContext& context)
      : grid_(context.model.grid),
        mask_(context.model.obstacle_mask),
        interpolate_(context.config.params<RelayParams>().interpolate) {
    for (const auto& entry : parseTargetSequence(context.config.params<RelayParams>().targets)) {
      sequence_.push_back(
          control::makeTargetDensity(entry.spec, grid_, mask_, targetOptions(context.config, &context.warnings)));
      switch_times_s_.push_back(entry.time_s);
    }
    initial_ = sequence_.front();
    epsilon_s_ = 1e-9 * context.config.dt_s;
  }
  const GridField& initialTarget() const override { return initial_; }
  void capAt(double cap_per_m2) override {
    for (auto& target : sequence_) control::capDensityInPlace(grid_, target, cap_per_m2, &mask_);
  }
  void update(double time_s, GridField& p_star) override {
    bool switched = false;
    while (index_ + 1 < static_cast<int>(sequence_.size()) &&
           time_s + epsilon_s_ >= switch_times_s_[static_cast<std::size_t>(index_) + 1]) {
      ++index_;
      switched = true;
    }
    const auto k = static_cast<std::size_t>(index_);
    if (!interpolate_ || k + 1 == sequence_.size()) {  // a jump, or the last target held
      if (switched) p_star = sequence_[k];  // same size: no allocation
      return;
    }
    const double s = std::clamp((time_s - switch_times_s_[k]) / (switch_times_s_[k + 1] - switch_times_s_[k]), 0.0, 1.0);
    if (s == 0.0)
      p_star = sequence_[k];  // exactly the target at its knot
    else
      p_star = (1.0 - s) * sequence_[k] + s * sequence_[k + 1];  // element-wise into p_star: no temporary
  }
  std::vector<double> switchTimes() const override { return {switch_times_s_.begin() + 1, switch_times_s_.end()}; }
  std::string switchKind() const override { return interpolate_ ? "knot" : "switch"; }
  // The target last reached or switched to (interpolated: the start of the current segment).
  void writeSummary(JsonObject& summary, const RunHistory&) const override { summary.add("target_index_final", index_); }

 private:
  control::Grid grid_;
  control::CellMask mask_;
  bool interpolate_ = false;
  std::vector<GridField> sequence_;
  std::vector<double> switch_times_s_;
  GridField initial_;
  double epsilon_s_ = 0.0;
  int index_ = 0;
};

// target moving-blob: a Gaussian circling the arena centre once per period, floored, masked and
// normalised like every target, capped if asked; rebuilt in place every period.
class MovingBlobTarget final : public TargetSchedule {
 public:
  explicit MovingBlobTarget(const PartBuildContext& context)
      : config_(context.config), grid_(context.model.grid), mask_(context.model.obstacle_mask) {
    initial_ = grid_.zeros();
    fill(0.0, initial_);
  }
  const GridField& initialTarget() const override { return initial_; }
  void capAt(double cap_per_m2) override { cap_per_m2_ = cap_per_m2; }
  void update(double time_s, GridField& p_star) override { fill(time_s, p_star); }

 private:
  void fill(double t_s, GridField& out) const {
    const ScenarioConfig& c = config_;
    const MovingBlobParams& p = c.params<MovingBlobParams>();
    const double turn = 2.0 * std::numbers::pi * t_s / p.period_s;
    const double orbit = 0.3 * std::min(c.arena_width_m, c.arena_height_m);
    const double cx = 0.5 * c.arena_width_m + orbit * std::cos(turn);
    const double cy = 0.5 * c.arena_height_m + orbit * std::sin(turn);
    // Smoothing a Gaussian by a Gaussian adds the variances.
    const double var = p.std_m * p.std_m + c.target_smoothing_m * c.target_smoothing_m;
    const double floor = c.target_floor / (c.arena_width_m * c.arena_height_m);
    const bool masked = mask_.size() == out.size();
    for (int iy = 0; iy < grid_.ny; ++iy)
      for (int ix = 0; ix < grid_.nx; ++ix) {
        const double dx = grid_.cellCenterX(ix) - cx, dy = grid_.cellCenterY(iy) - cy;
        const bool blocked = masked && mask_(iy, ix) != 0;
        out(iy, ix) = (blocked ? 0.0 : std::exp(-0.5 * (dx * dx + dy * dy) / var)) + floor;
      }
    out /= control::integrate(grid_, out);
    if (cap_per_m2_ > 0.0) control::capDensityInPlace(grid_, out, cap_per_m2_, &mask_);
  }

  ScenarioConfig config_;
  control::Grid grid_;
  control::CellMask mask_;
  GridField initial_;
  double cap_per_m2_ = 0.0;
};

}  // namespace

void registerTargetSchedules(PartRegistry& registry) {
  TargetScheduleRegistration relay;
  relay.name = "relay";
  relay.description = "a sequence of targets with switch times, jumping or interpolated (applies when targets is set)";
  relay.params<RelayParams>().add([] {
    ParameterSpec spec = textParameter("targets", "relay: target sequence SPEC@T,SPEC@T,... (T in s, first 0); "
                                       "empty = the fixed `target`", partField(&RelayParams::targets),
                                       "empty or SPEC@T,... with T ascending from 0, e.g. two-blobs@0,ring@10", true);
    spec.parse = [](ScenarioConfig& c, const std::string& text) {
      const auto begin = text.find_first_not_of(" \t");
      const std::string trimmed = begin == std::string::npos ? "" : text.substr(begin, text.find_last_not_of(" \t") - begin + 1);
      if (!trimmed.empty()) parseTargetSequence(trimmed);
      c.params<RelayParams>().targets = trimmed;
    };
    return spec;
  }());
  relay.params<RelayParams>().flag("targets-interpolate",
                                   "move the target continuously: p* = (1 - s) p_k + s p_k+1 between the targets "
                                   "of `targets` at T_k and T_k+1 (s from 0 to 1), the last one held; false: jumps",
                                   &RelayParams::interpolate);
  relay.applies = [](const ScenarioConfig& c) { return !c.params<RelayParams>().targets.empty(); };
  relay.validate = [](const ScenarioConfig& c, std::vector<std::string>& warnings) {
    const RelayParams& relay_params = c.params<RelayParams>();
    const std::string& targets = relay_params.targets;
    if (targets.empty()) {
      if (relay_params.interpolate)
        throw InputError("targets-interpolate = true needs a target sequence to interpolate: set targets to "
                         "SPEC@T,SPEC@T,... with at least 2 targets (targets is empty)");
      return;
    }
    const auto sequence = parseTargetSequence(targets);
    if (relay_params.interpolate && sequence.size() < 2)
      throw InputError("targets-interpolate = true with targets = '" + targets +
                       "': one target, nothing to interpolate between; give at least 2 (SPEC@T,SPEC@T,...)");
    for (const auto& entry : sequence) {
      control::TargetOptions options = targetOptions(c);
      options.parameter = "targets entry";
      control::checkTargetSpec(entry.spec, options);
    }
    if (c.params<MovingBlobParams>().period_s > 0.0)
      throw InputError("targets and moving-blob-period are both set: choose a target sequence or a moving blob");
    if (sequence.back().time_s >= c.duration_s)
      warnings.push_back("targets: the " + std::string(relay_params.interpolate ? "last target's time " : "switch at ") +
                         formatDouble(sequence.back().time_s) + " s is not before the end of the run (duration = " +
                         formatDouble(c.duration_s) + " s)" +
                         (relay_params.interpolate ? ": the interpolated target never reaches it" : ""));
  };
  relay.build = [](const PartBuildContext& context) { return std::make_unique<RelayTarget>(context); };
  registry.add(std::move(relay));

  TargetScheduleRegistration blob;
  blob.name = "moving-blob";
  blob.description = "a Gaussian blob circling the arena centre (applies when moving-blob-period > 0)";
  blob.params<MovingBlobParams>()
      .number("moving-blob-period", "s",
              "> 0: the target is a Gaussian blob circling the arena centre once per period "
              "(radius 0.3 min(W, H)); 0 = off", &MovingBlobParams::period_s, Range::nonNegative())
      .number("moving-blob-std", "m", "standard deviation of the moving blob", &MovingBlobParams::std_m,
              Range::positive());
  blob.applies = [](const ScenarioConfig& c) { return c.params<MovingBlobParams>().period_s > 0.0; };
  blob.build = [](const PartBuildContext& context) { return std::make_unique<MovingBlobTarget>(context); };
  registry.add(std::move(blob));

  TargetScheduleRegistration fixed;
  fixed.name = "static";
  fixed.description = "the fixed `target` (when no other schedule applies)";
  fixed.applies = [](const ScenarioConfig&) { return true; };
  fixed.validate = [](const ScenarioConfig& c, std::vector<std::string>&) {
    control::checkTargetSpec(c.target, targetOptions(c));  // the spec, an image's header: cheap
  };
  fixed.build = [](const PartBuildContext& context) { return std::make_unique<StaticTarget>(context); };
  registry.add(std::move(fixed));
}

}  // namespace swarm::scenario

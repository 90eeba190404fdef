// The target schedules, chosen by --target-schedule: static (the fixed `target`), relay (a sequence
// of targets with switch times, jumping or interpolated between them) and moving-blob (a Gaussian
// circling the arena centre).
#include <swarm/common/format.hpp>
#include <swarm/common/text.hpp>
#include <swarm/control/packing.hpp>
#include <swarm/control/target.hpp>
#include <swarm/scenario/outputs.hpp>
#include <swarm/scenario/registry.hpp>

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <sstream>

namespace swarm::scenario {
namespace {

// target static's own parameter.
struct StaticTargetParams {
  std::string spec = "two-blobs";  // p_star spec (target grammar)
};

// target relay's own parameters.
struct RelayParams {
  std::string targets = "two-blobs@0,ring@10,corner@20";  // "SPEC@T0,SPEC@T1,..." (T0 = 0, ascending)
  // false: p* jumps to target k at T_k. true: p*(t) = (1 - s) p_k + s p_{k+1} with
  // s = (t - T_k) / (T_{k+1} - T_k) on [T_k, T_{k+1}], the last target held from its time on.
  bool interpolate = false;
};

// target moving-blob's own parameters.
struct MovingBlobParams {
  double period_s = 20.0;  // the blob circles the arena once per period
  double std_m = 0.08;     // the blob's Gaussian std
};

// One entry of a relay target sequence: spec from time_s on.
struct TargetSwitch {
  std::string spec;
  double time_s = 0.0;
};

// Parses "SPEC@T,SPEC@T,..." (a spec may hold commas, e.g. cosine:1,0,0.5@10: everything up to
// the next '@' belongs to the spec). Times in s, the first 0, strictly ascending. Throws InputError.
std::vector<TargetSwitch> parseTargetSequence(const std::string& text) {
  const auto fail = [&](const std::string& why) {
    return InputError("target sequence '" + text + "': " + why +
                      " (expected SPEC@T,SPEC@T,... with times in s, the first 0, strictly ascending)");
  };
  std::vector<TargetSwitch> sequence;
  std::string pending;  // spec pieces up to the next '@' (specs may hold commas)
  std::stringstream stream(text);
  for (std::string item; std::getline(stream, item, ',');) {
    pending += (pending.empty() ? "" : ",") + item;
    const auto at = pending.rfind('@');
    if (at == std::string::npos) continue;
    TargetSwitch entry;
    entry.spec = trim(pending.substr(0, at));
    const std::string time_text = trim(pending.substr(at + 1));
    pending.clear();
    if (entry.spec.empty()) throw fail("empty spec before '@" + time_text + "'");
    try {
      entry.time_s = parseNumberInRange(time_text, Range{});
    } catch (const InputError&) {
      throw fail("time '" + time_text + "' of '" + entry.spec + "' is not a number");
    }
    if (entry.time_s < 0) throw fail("negative time " + time_text);
    if (sequence.empty() && entry.time_s != 0.0) throw fail("the first target must start at 0, not " + time_text);
    if (!sequence.empty() && entry.time_s <= sequence.back().time_s)
      throw fail("time " + time_text + " of '" + entry.spec + "' is not after " + formatNumber(sequence.back().time_s));
    sequence.push_back(entry);
  }
  if (!trim(pending).empty()) throw fail("'" + trim(pending) + "' has no '@TIME'");
  if (sequence.empty()) throw fail("no targets");
  return sequence;
}

// target static: the fixed `target` spec.
class StaticTarget final : public TargetSchedule {
 public:
  explicit StaticTarget(const PartBuildContext& context)
      : target_(control::makeTargetDensity(context.params<StaticTargetParams>().spec, context.model.grid,
                                           context.model.obstacle_mask, context.model.targetOptions(&context.warnings))) {}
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
        interpolate_(context.params<RelayParams>().interpolate) {
    for (const auto& entry : parseTargetSequence(context.params<RelayParams>().targets)) {
      sequence_.push_back(
          control::makeTargetDensity(entry.spec, grid_, mask_, context.model.targetOptions(&context.warnings)));
      switch_times_s_.push_back(entry.time_s);
    }
    initial_ = sequence_.front();
    epsilon_s_ = 1e-9 * context.model.dt_s;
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
      : params_(context.params<MovingBlobParams>()),
        grid_(context.model.grid),
        mask_(context.model.obstacle_mask),
        smoothing_m_(context.model.target_smoothing_m),
        floor_fraction_(context.model.target_floor_fraction) {
    initial_ = grid_.zeros();
    fill(0.0, initial_);
  }
  const GridField& initialTarget() const override { return initial_; }
  void capAt(double cap_per_m2) override { cap_per_m2_ = cap_per_m2; }
  void update(double time_s, GridField& p_star) override { fill(time_s, p_star); }

 private:
  void fill(double t_s, GridField& out) const {
    const double turn = 2.0 * std::numbers::pi * t_s / params_.period_s;
    const double orbit = 0.3 * std::min(grid_.width_m, grid_.height_m);
    const double cx = 0.5 * grid_.width_m + orbit * std::cos(turn);
    const double cy = 0.5 * grid_.height_m + orbit * std::sin(turn);
    // Smoothing a Gaussian by a Gaussian adds the variances.
    const double var = params_.std_m * params_.std_m + smoothing_m_ * smoothing_m_;
    for (int iy = 0; iy < grid_.ny; ++iy)
      for (int ix = 0; ix < grid_.nx; ++ix) {
        const double dx = grid_.cellCenterX(ix) - cx, dy = grid_.cellCenterY(iy) - cy;
        out(iy, ix) = std::exp(-0.5 * (dx * dx + dy * dy) / var);
      }
    control::finishTargetInPlace(grid_, mask_, floor_fraction_, out, "target schedule moving-blob");
    if (cap_per_m2_ > 0.0) control::capDensityInPlace(grid_, out, cap_per_m2_, &mask_);
  }

  MovingBlobParams params_;
  control::Grid grid_;
  control::CellMask mask_;
  double smoothing_m_ = 0.0, floor_fraction_ = 0.0;
  GridField initial_;
  double cap_per_m2_ = 0.0;
};

}  // namespace

void registerTargetSchedules(PartRegistry& registry) {
  TargetScheduleRegistration fixed;
  fixed.name = "static";
  fixed.description = "the fixed `target`";
  fixed.params<StaticTargetParams>().text(
      "target", "target density p_star spec", &StaticTargetParams::spec,
      "uniform, two-blobs, ring, cosine:KX,KY,AMP, image:PATH, npy:PATH, csv:PATH, text:WORD, ...", false);
  fixed.validate = [](const SectionCheck& check) {  // the spec, an image's header: cheap
    control::checkTargetSpec(check.params<StaticTargetParams>().spec, check.model.targetOptions());
  };
  fixed.build = [](const PartBuildContext& context) { return std::make_unique<StaticTarget>(context); };
  registry.add(std::move(fixed));

  TargetScheduleRegistration relay;
  relay.name = "relay";
  relay.description = "a sequence of targets with switch times, jumping or interpolated";
  relay.params<RelayParams>()
      .add([] {
        ParameterSpec spec = textParameter("targets", "relay: target sequence SPEC@T,SPEC@T,... (T in s, first 0)",
                                           sectionField(&RelayParams::targets),
                                           "SPEC@T,... with T ascending from 0, e.g. two-blobs@0,ring@10", false);
        spec.parse = [](ScenarioConfig& c, const std::string& text) {
          const std::string trimmed = trim(text);
          if (trimmed.empty()) throw InputError("empty; allowed: SPEC@T,... with T ascending from 0, e.g. two-blobs@0,ring@10");
          parseTargetSequence(trimmed);
          c.params<RelayParams>().targets = trimmed;
        };
        return spec;
      }())
      .flag("targets-interpolate",
            "move the target continuously: p* = (1 - s) p_k + s p_k+1 between the targets of `targets` at T_k and "
            "T_k+1 (s from 0 to 1), the last one held; false: jumps",
            &RelayParams::interpolate);
  relay.validate = [](const SectionCheck& check) {
    const RelayParams& relay_params = check.params<RelayParams>();
    const std::string& targets = relay_params.targets;
    const auto sequence = parseTargetSequence(targets);
    if (relay_params.interpolate && sequence.size() < 2)
      throw InputError("targets-interpolate = true with targets = '" + targets +
                       "': one target, nothing to interpolate between; give at least 2 (SPEC@T,SPEC@T,...)");
    for (const auto& entry : sequence) {
      control::TargetOptions options = check.model.targetOptions();
      options.parameter = "targets entry";
      control::checkTargetSpec(entry.spec, options);
      if (const std::string late = offControlPeriod("targets: the switch to '" + entry.spec + "'", entry.time_s,
                                                    check.model.dt_s);
          !late.empty() && !relay_params.interpolate)
        check.warnings.push_back(late);
    }
    if (sequence.back().time_s >= check.model.duration_s)
      check.warnings.push_back(
          "targets: the " + std::string(relay_params.interpolate ? "last target's time " : "switch at ") +
          formatDouble(sequence.back().time_s) + " s is not before the end of the run (duration = " +
          formatDouble(check.model.duration_s) + " s)" +
          (relay_params.interpolate ? ": the interpolated target never reaches it" : ""));
  };
  relay.build = [](const PartBuildContext& context) { return std::make_unique<RelayTarget>(context); };
  registry.add(std::move(relay));

  TargetScheduleRegistration blob;
  blob.name = "moving-blob";
  blob.description = "a Gaussian blob circling the arena centre";
  blob.params<MovingBlobParams>()
      .number("moving-blob-period", "s",
              "the target is a Gaussian blob circling the arena centre once per period (radius 0.3 min(W, H))",
              &MovingBlobParams::period_s, Range::positive())
      .number("moving-blob-std", "m", "standard deviation of the moving blob", &MovingBlobParams::std_m,
              Range::positive());
  blob.build = [](const PartBuildContext& context) { return std::make_unique<MovingBlobTarget>(context); };
  registry.add(std::move(blob));
}

}  // namespace swarm::scenario

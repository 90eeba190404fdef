// controller field-diffusion: localisation-free stochastic control (Li et al., IROS 2017;
// control/field_diffusion.hpp). A robot senses only p* where it stands and random-walks with
// D = D_mean / (p* A), so the swarm's stationary density is p*. Every fd-walk-period it draws two
// normals from its own stream (seeded by seed, walk step, robot) and holds
//   v = sqrt(2 (D - sigma) / tau) (n1, n2)
// for that period tau, a displacement of sqrt(2 (D - sigma) tau) N(0, I): the plant's own diffusion
// sigma makes up the rest. A longer tau asks for slower speeds (1 / sqrt(tau)) but steps further
// before sensing again. D is capped where the speed limit would clip the walk (fd-max-diffusion).
#include <swarm/common/parallel.hpp>
#include <swarm/control/field_diffusion.hpp>
#include <swarm/scenario/outputs.hpp>
#include <swarm/scenario/registry.hpp>

#include <cmath>
#include <limits>
#include <memory>

namespace swarm::scenario {
namespace {

constexpr std::uint64_t kFieldDiffusionStream = 0x66646966ull;  // "fdif"

struct FieldDiffusionParams {
  double diffusion_at_mean_m2_per_s = 0.005;  // D_mean
  double walk_period_s = 0.5;                 // tau
  double max_diffusion_m2_per_s = 0.0;        // 0 = auto: max-speed^2 tau / 8
};

// The cap that keeps a 2-sigma velocity component, 2 sqrt(2 D / tau), at the speed limit.
double automaticCap(double speed_limit_m_per_s, double walk_period_s) {
  if (!std::isfinite(speed_limit_m_per_s)) return std::numeric_limits<double>::infinity();
  return speed_limit_m_per_s * speed_limit_m_per_s * walk_period_s / 8.0;
}

class FieldDiffusionController final : public Controller {
 public:
  FieldDiffusionController(const SimulationModel& m, const FieldDiffusionParams& params, double cap_m2_per_s,
                           std::uint64_t seed)
      : params_(params), cap_m2_per_s_(cap_m2_per_s), seed_(seed), grid_(m.grid), sigma_m2_per_s_(m.sigma_m2_per_s),
        held_m_per_s_(PointArray::Zero(m.robots, 2)) {
    setTarget(m.p_star);
  }

  void compute(const ControlInput& in, ControlOutput& out, StageTimer& /*timer*/) override {
    if (!(in.p_star.array() == target_.array()).all()) setTarget(in.p_star);  // a schedule moved p*
    const auto step = static_cast<std::int64_t>(std::floor(in.time_s / params_.walk_period_s + 1e-9));
    const ScalarArray& sensed = *in.sensed_p_star;
    const int n = in.robots;
    if (step > last_step_) {
      const std::uint64_t step_seed = Rng::streamSeed(seed_, static_cast<std::uint64_t>(step));
      const int chunks = chunkCount(n, 4096, 64);
      defaultThreadPool().run(chunks, [&](int chunk) {
        for (int i = static_cast<int>(static_cast<long long>(n) * chunk / chunks);
             i < static_cast<int>(static_cast<long long>(n) * (chunk + 1) / chunks); ++i) {
          Rng rng(Rng::streamSeed(step_seed, static_cast<std::uint64_t>(i)));
          const double n1 = rng.normal(), n2 = rng.normal();
          const Vec2 v = law_->velocityCommand(sensed(i), params_.walk_period_s, n1, n2);
          held_m_per_s_(i, 0) = v.x();
          held_m_per_s_(i, 1) = v.y();
        }
      });
      last_step_ = step;
    }
    out.velocity_targets_m_per_s = held_m_per_s_;
  }

  void writeSummary(JsonObject& summary, const RunHistory&) const override {
    JsonObject f;
    f.add("diffusion_at_mean_m2_per_s", params_.diffusion_at_mean_m2_per_s)
        .add("walk_period_s", params_.walk_period_s)
        .add("diffusion_min_m2_per_s", law_->minDiffusion_m2_per_s())
        .add("diffusion_max_m2_per_s", law_->maxDiffusion_m2_per_s())
        .add("diffusion_cap_m2_per_s", cap_m2_per_s_)
        .add("capped_below_per_m2", law_->cappedBelow_per_m2())
        .add("plant_diffusion_m2_per_s", sigma_m2_per_s_);
    summary.add("field_diffusion", f);
  }

 private:
  void setTarget(const GridField& p_star) {
    target_ = p_star;
    law_ = std::make_unique<control::FieldDiffusionLaw>(
        grid_, p_star, control::FieldDiffusionParams{params_.diffusion_at_mean_m2_per_s, sigma_m2_per_s_, cap_m2_per_s_});
  }

  FieldDiffusionParams params_;
  double cap_m2_per_s_;
  std::uint64_t seed_;
  control::Grid grid_;
  double sigma_m2_per_s_;
  GridField target_;
  std::unique_ptr<control::FieldDiffusionLaw> law_;
  PointArray held_m_per_s_;
  std::int64_t last_step_ = -1;
};

}  // namespace

void registerFieldDiffusionController(PartRegistry& registry) {
  ControllerRegistration r;
  r.name = "field-diffusion";
  r.description =
      "localisation-free stochastic control (Li et al., IROS 2017): a robot senses only p* where it stands and "
      "random-walks with D = fd-diffusion / (p* A)";
  r.traits.knowledge = RobotKnowledge::LocalSensor;
  r.params<FieldDiffusionParams>()
      .number("fd-diffusion", "m^2/s", "D_mean, the walk's coefficient where p* is at its mean 1 / A",
              &FieldDiffusionParams::diffusion_at_mean_m2_per_s, Range::positive())
      .number("fd-walk-period", "s", "a robot draws a new step and holds its velocity for this long (at least dt)",
              &FieldDiffusionParams::walk_period_s, Range::positive())
      .number("fd-max-diffusion", "m^2/s",
              "the largest D; 0 = auto: max-speed^2 x fd-walk-period / 8, where a 2-sigma velocity component reaches "
              "max-speed (where the cap binds the stationary density is above p*)",
              &FieldDiffusionParams::max_diffusion_m2_per_s, Range::nonNegative());
  r.validate = [](const SectionCheck& check) {
    const FieldDiffusionParams& p = check.params<FieldDiffusionParams>();
    if (p.walk_period_s < check.model.dt_s * (1.0 - 1e-12))
      throw InputError("fd-walk-period = " + formatDouble(p.walk_period_s) + " s: below the control period dt = " +
                       formatDouble(check.model.dt_s) + " s (a robot senses and draws at most once a period)");
    if (p.diffusion_at_mean_m2_per_s <= check.model.sigma_m2_per_s)
      throw InputError("fd-diffusion = " + formatDouble(p.diffusion_at_mean_m2_per_s) +
                       " m^2/s: must exceed the plant's own diffusion sigma = " + formatDouble(check.model.sigma_m2_per_s) +
                       " m^2/s (the law commands D - sigma)");
  };
  r.build = [](const PartBuildContext& context) {
    const SimulationModel& m = context.model;
    const FieldDiffusionParams& p = context.params<FieldDiffusionParams>();
    const double cap = p.max_diffusion_m2_per_s > 0 ? p.max_diffusion_m2_per_s
                                                    : automaticCap(m.speed_limit_m_per_s, p.walk_period_s);
    const double area = m.arena.width_m * m.arena.height_m;
    const double d_min = p.diffusion_at_mean_m2_per_s / (m.p_star.maxCoeff() * area);
    if (d_min < m.sigma_m2_per_s)
      throw InputError("fd-diffusion = " + formatDouble(p.diffusion_at_mean_m2_per_s) + " m^2/s: at p*'s peak D = " +
                       formatDouble(d_min) + " m^2/s is below the plant's own diffusion sigma = " +
                       formatDouble(m.sigma_m2_per_s) + " m^2/s; use at least " +
                       formatDouble(m.sigma_m2_per_s * m.p_star.maxCoeff() * area));
    if (d_min > cap)
      throw InputError("fd-max-diffusion: the cap " + formatDouble(cap) + " m^2/s (" +
                       (p.max_diffusion_m2_per_s > 0 ? std::string("as set") : std::string("from max-speed")) +
                       ") is below D at p*'s peak, " + formatDouble(d_min) +
                       " m^2/s: lower fd-diffusion or raise the cap (or max-speed, fd-walk-period)");
    auto law = std::make_unique<FieldDiffusionController>(m, p, cap, context.streamSeed(kFieldDiffusionStream));
    const double d_max = p.diffusion_at_mean_m2_per_s / (m.p_star.minCoeff() * area);
    if (d_max > cap)
      context.warnings.push_back("field-diffusion: D is capped at " + formatDouble(cap) + " m^2/s where p* < " +
                                 formatDouble(p.diffusion_at_mean_m2_per_s / (cap * area)) +
                                 " /m^2 (fd-max-diffusion); there the stationary density is above p*");
    return law;
  };
  registry.add(std::move(r));
}

}  // namespace swarm::scenario

// plant box2d: disc robots in Box2D, each following its velocity target with a PD tracker. The
// actuator noise is a force disturbance calibrated with the tracker's kp (docs/engine.md), so the
// tracker and the noise live here together. physics-regions = 1 is one engine::World; K >= 2 (auto,
// the default, from the robot count) is engine::PartitionedWorld: K strips stepped in parallel, the
// same tracker and stages. In a run across MPI ranks (ranks.hpp) the strips are shared out among
// the ranks, and the tracker's state travels with a robot that changes rank.
#include <swarm/common/format.hpp>
#include <swarm/common/parallel.hpp>
#include <swarm/common/stop.hpp>
#include <swarm/control/pd_tracker.hpp>
#include <swarm/engine/partitioned_world.hpp>
#include <swarm/engine/placement.hpp>
#include <swarm/engine/world.hpp>
#include <swarm/common/text.hpp>
#include <swarm/scenario/outputs.hpp>
#include <swarm/scenario/parts/box2d_setup.hpp>
#include <swarm/scenario/ranks.hpp>
#include <swarm/scenario/registry.hpp>

#include <algorithm>
#include <cmath>
#include <memory>
#include <numeric>
#include <type_traits>

namespace swarm::scenario {
namespace {

// plant box2d's own parameters.
constexpr int kAutoRegions = 0;
struct Box2dPlantParams {
  double kp_per_s = 20.0;            // tracker proportional gain (also calibrates the noise)
  double kd = 0.0;                   // tracker derivative gain, dimensionless
  double max_accel_m_per_s2 = 50.0;  // force limit = mass * max_accel (inf allowed)
  // Box2D worlds stepped in parallel (engine::PartitionedWorld); 1 = one engine::World; kAutoRegions
  // (the default) = chosen from N and the arena (PartitionedWorld::autoRegions).
  int physics_regions = kAutoRegions;
  engine::GhostMode ghosts = engine::GhostMode::Dynamic;
};

constexpr int kMaxBox2dStepsPerSubstep = 1000;

// The Box2D steps a substep needs so that the noise's velocity spread, not only the command, stays
// inside Box2D's per-step clamp; InputError beyond kMaxBox2dStepsPerSubstep, or above 1 for strips
// (regions >= 2). From the model's scalars: validation refuses it before anything is built.
int checkNoiseSteps(const ModelSpec& m, const Box2dPlantParams& p, int regions) {
  const engine::ActuatorNoise noise{m.sigma_m2_per_s, p.kp_per_s};
  const int parts = engine::box2dStepsForNoise(noise, 0.5 / box2dBodyRange(m).median_radius_m, m.substep_s());
  const auto why = [&] {
    return "sigma = " + formatDouble(m.sigma_m2_per_s) + " m^2/s with kp = " + formatDouble(p.kp_per_s) +
           " 1/s moves robots of radius " + formatWith("%.6g", m.type_a.radius_m) + " m up to " +
           formatWith("%.3g", engine::noiseSpeedBound(noise)) + " m/s: ";
  };
  if (parts > kMaxBox2dStepsPerSubstep)
    throw InputError(why() + "Box2D would need " + std::to_string(parts) + " steps per substep (at most " +
                     std::to_string(kMaxBox2dStepsPerSubstep) + "); use larger robots, less noise or the ideal plant");
  if (regions >= 2 && parts > 1)
    throw InputError(why() + "each substep needs " + std::to_string(parts) +
                     " Box2D steps, which physics-regions >= 2 does not do (its strips take one step a substep); "
                     "use physics-regions = 1, larger robots or less noise");
  return parts;
}

// Box2D's contacts are soft: it pushes overlapping discs apart over several steps, while each
// substep's noise kick of about sqrt(2 sigma h) drives them together again. Measured in the paper's
// setup (docs/engine.md), the deepest overlap of a run is about (kick / r)^2 = 2 sigma h / r^2 of the
// radius: 0.2-0.36 r at 4 substeps, 0.05 r at 16. Above kMaxExpectedOverlap of r that is worth a warning.
constexpr double kMaxExpectedOverlap = 0.1;

void warnAboutSoftContacts(const ModelSpec& m, std::vector<std::string>& warnings) {
  const double r = std::min(m.type_a.radius_m, m.robots_b > 0 ? m.type_b.radius_m : m.type_a.radius_m);
  const double overlap = 2.0 * m.sigma_m2_per_s * m.substep_s() / (r * r);
  if (!(overlap > kMaxExpectedOverlap)) return;
  const double substeps = std::ceil(2.0 * m.sigma_m2_per_s * m.dt_s / (kMaxExpectedOverlap * r * r));
  warnings.push_back("robots will overlap by up to about " + formatWith("%.2g", overlap) + " of their radius (" +
                     formatNumber(r) + " m): each substep's noise kick sqrt(2 sigma h) = " +
                     formatWith("%.3g", std::sqrt(2.0 * m.sigma_m2_per_s * m.substep_s())) +
                     " m is large against Box2D's soft contacts (expected deepest overlap ~ 2 sigma h / r^2 of r, "
                     "docs/engine.md); substeps = " + formatNumber(substeps) + " brings it to " +
                     formatWith("%.2g", kMaxExpectedOverlap) + " r");
}

std::string jsonArray(const std::vector<double>& values) {
  std::string text = "[";
  for (std::size_t i = 0; i < values.size(); ++i) text += (i == 0 ? "" : ", ") + jsonNumber(values[i]);
  return text + "]";
}

// WorldT: engine::World or engine::PartitionedWorld (the same interface).
template <class WorldT>
class Box2dPlant final : public Plant {
 public:
  Box2dPlant(const PlantBuildContext& context, std::unique_ptr<WorldT> world) : world_(std::move(world)) {
    const Box2dPlantParams& p = context.params<Box2dPlantParams>();
    gains_ = control::PdGains{p.kp_per_s, p.kd};
    const SimulationModel& m = context.model;
    const int parts = checkNoiseSteps(m, p, std::is_same_v<WorldT, engine::PartitionedWorld> ? 2 : 1);
    if (parts != world_->box2dStepsPerSubstep(m.substep_s()))
      throw ContractError("Box2dPlant: " + std::to_string(parts) + " noise steps from the model, " +
                          std::to_string(world_->box2dStepsPerSubstep(m.substep_s())) + " from the world");
    if (parts > 1)
      context.warnings.push_back("the actuator noise (sigma = " + formatDouble(m.sigma_m2_per_s) + " m^2/s, kp = " +
                                 formatDouble(p.kp_per_s) + " 1/s) moves these small robots up to " +
                                 formatWith("%.3g", world_->noiseSpeedBound()) + " m/s: each substep is stepped as " +
                                 std::to_string(parts) + " Box2D steps (that many times the physics cost), so Box2D's "
                                 "per-step translation limit does not cut the noise");
    mass_kg_ = m.mass_kg;
    max_force_N_ = m.mass_kg * p.max_accel_m_per_s2;
    substeps_ = m.substeps;
    substep_s_ = m.substep_s();
    tracker_.reset(world_->robotCount());
    if constexpr (std::is_same_v<WorldT, engine::PartitionedWorld>) {
      across_ranks_ = world_->ranks() > 1;
      if (across_ranks_) world_->carryAcrossRanks(&tracker_.previous_error_m_per_s);
    }
    context.initial_state.positions_m = world_->positions();
  }

  void step(const PointArray& velocity_targets_m_per_s, double /*dt_s*/, SwarmState& state, StageTimer& timer) override {
    const PhaseStopCheck stop("the physics of a control period");  // a million bodies take seconds a period
    for (int sub = 0; sub < substeps_; ++sub) {
      if (across_ranks_) {  // every rank takes every substep: a failure here stops them all in the world's step
        try {
          trackerForces(velocity_targets_m_per_s, state, timer);
        } catch (...) {
          noteLocalFailure(std::current_exception());
        }
      } else {
        if (sub > 0) stop.throwIfDue();  // across ranks, a stop waits for the period's end (the ranks' meeting)
        trackerForces(velocity_targets_m_per_s, state, timer);
      }
      if constexpr (std::is_same_v<WorldT, engine::World>) world_->step(state.forces_N, substep_s_, 1, &stop);
      else world_->step(state.forces_N, substep_s_, 1);
      timer.elapsed(Stage::Physics);
    }
    if constexpr (std::is_same_v<WorldT, engine::PartitionedWorld>) world_->synchronise();
    state.positions_m = world_->positions();
    state.velocities_m_per_s = world_->velocities();
    timer.finished(Stage::Physics);
  }

  void freezeRobot(int index) override { world_->freezeRobot(index); }
  engine::ContactStats contacts() const override { return world_->contacts(); }
  // Half of the speed at which one substep reaches Box2D's translation limit: room for the noise.
  double maxCommandSpeed_m_per_s() const override { return 0.5 * world_->maxSafeSpeed(substep_s_); }
  std::string maxCommandSpeedReason() const override {
    return "faster robots would exceed Box2D's per-substep translation limit (raise substeps to allow more)";
  }
  double engineStepSeconds() const override { return world_->box2dStepSeconds(); }

  // How the plant ran: the physics regions used and the partition's figures.
  void writeSummary(JsonObject& summary, const RunHistory& /*history*/) const override {
    if constexpr (std::is_same_v<WorldT, engine::PartitionedWorld>) {
      const engine::PartitionStats& s = world_->stats();
      const double simulated_s = static_cast<double>(s.substeps) * substep_s_;
      JsonObject partition;
      partition.add("axis", s.axis == 0 ? "x" : "y")
          .addRaw("cuts_m", jsonArray(s.cuts_m))
          .add("ghost_margin_m", s.ghost_margin_m)
          .add("ghost_mode", s.ghosts == engine::GhostMode::Kinematic ? "kinematic" : "dynamic")
          .add("mean_ghosts", s.substeps > 0 ? static_cast<double>(s.ghost_substeps) / s.substeps : 0.0)
          .add("migrations", s.migrations)
          .add("migrations_per_s", simulated_s > 0 ? s.migrations / simulated_s : 0.0)
          .add("rebalances", s.rebalances)
          .add("rebalance_moves", s.rebalance_moves)
          .add("ghosts_created", s.ghosts_created)
          .add("parallel_wall_s", s.parallel_wall_s)
          .add("serial_s", s.serial_s)
          .addRaw("region_step_s", jsonArray(s.region_step_s))
          .addRaw("region_exchange_s", jsonArray(s.region_exchange_s))
          .add("region_step_max_s", *std::max_element(s.region_step_s.begin(), s.region_step_s.end()))
          .add("region_step_sum_s", std::accumulate(s.region_step_s.begin(), s.region_step_s.end(), 0.0))
          .add("region_exchange_sum_s", std::accumulate(s.region_exchange_s.begin(), s.region_exchange_s.end(), 0.0))
          .add("region_cpu_sum_s", std::accumulate(s.region_cpu_s.begin(), s.region_cpu_s.end(), 0.0))
          .add("region_step_cpu_sum_s", std::accumulate(s.region_step_cpu_s.begin(), s.region_step_cpu_s.end(), 0.0))
          .add("critical_cpu_s", s.critical_cpu_s);
      if (s.ranks > 1) {
        // What each rank sent per control period (bytes handed to MPI, counted by the engine).
        const double periods = static_cast<double>(s.substeps) / substeps_;
        std::vector<double> halo, gather, reduce, total;
        for (const engine::RankTraffic& t : s.rank_traffic) {
          halo.push_back(periods > 0 ? t.halo_bytes / periods : 0.0);
          gather.push_back(periods > 0 ? t.gather_bytes / periods : 0.0);
          reduce.push_back(periods > 0 ? t.reduce_bytes / periods : 0.0);
          total.push_back(periods > 0 ? t.total() / periods : 0.0);
        }
        JsonObject ranks;
        ranks.add("ranks", s.ranks)
            .addRaw("halo_bytes_per_period", jsonArray(halo))
            .addRaw("gather_bytes_per_period", jsonArray(gather))
            .addRaw("reduce_bytes_per_period", jsonArray(reduce))
            .addRaw("bytes_sent_per_period", jsonArray(total))
            .add("rank0_communication_wall_s", s.communication_wall_s);
        partition.add("across_ranks", ranks);
      }
      summary.add("physics_regions", s.regions).add("partition", partition);
    } else {
      summary.add("physics_regions", 1);
    }
  }

 private:
  // A rank's forces are right for the robots it owns (the rows it reads; velocities() holds the
  // others' as of the last period).
  void trackerForces(const PointArray& velocity_targets_m_per_s, SwarmState& state, StageTimer& timer) {
    control::computeTrackerForces(gains_, mass_kg_, max_force_N_, velocity_targets_m_per_s, world_->velocities(),
                                  substep_s_, tracker_, state.forces_N);
    timer.finished(Stage::Tracker);
  }
  void noteLocalFailure(std::exception_ptr error) {
    if constexpr (std::is_same_v<WorldT, engine::PartitionedWorld>) world_->noteLocalFailure(error);
    else std::rethrow_exception(error);
  }

  std::unique_ptr<WorldT> world_;
  bool across_ranks_ = false;
  control::PdGains gains_;
  control::PdTrackerState tracker_;
  ScalarArray mass_kg_, max_force_N_;
  int substeps_ = 1;
  double substep_s_ = 0.0;
};

std::unique_ptr<Plant> buildBox2dPlant(const PlantBuildContext& context) {
  const SimulationModel& m = context.model;
  const Box2dPlantParams& p = context.params<Box2dPlantParams>();
  control::validateGains(control::PdGains{p.kp_per_s, p.kd}, m.substep_s());
  const engine::WorldDescription description =
      box2dWorldDescription(m, context.params<Box2dSolverParams>(), p.kp_per_s);
  const std::uint64_t noise_seed = context.streamSeed(kActuatorNoiseStream);
  int regions = p.physics_regions;
  if (regions == kAutoRegions) {
    regions = engine::PartitionedWorld::autoRegions(description);
    const int steps = engine::box2dStepsForNoise(description, m.substep_s());
    if (regions > 1 && steps > 1) {  // strips take one Box2D step a substep: one world rather than an error
      context.warnings.push_back("physics-regions auto: 1 world, not " + std::to_string(regions) +
                                 " strips: the actuator noise needs " + std::to_string(steps) +
                                 " Box2D steps a substep, which strips do not take (substeps = " +
                                 std::to_string(m.substeps * steps) + " would allow them)");
      regions = 1;
    }
  }
  if (const RankMeetings* ranks = runMeetings(); ranks != nullptr && regions < ranks->ranks())
    throw InputError("physics-regions = " +
                     (p.physics_regions == kAutoRegions ? "auto (" + std::to_string(regions) + " here)" : std::to_string(regions)) +
                     ": a run across " + std::to_string(ranks->ranks()) + " MPI ranks needs at least " +
                     std::to_string(ranks->ranks()) + " strips, one or more a rank (allowed up to " +
                     std::to_string(engine::PartitionedWorld::maxRegions(description, engine::PartitionOptions{})) +
                     " here): set --physics-regions");
  if (regions == 1)  // one World, one noise stream in robot order
    return std::make_unique<Box2dPlant<engine::World>>(
        context, std::make_unique<engine::World>(description, context.start_positions_m, noise_seed));
  engine::PartitionOptions options;
  options.regions = regions;
  options.ghosts = p.ghosts;
  options.ranks = claimRunRanks();  // null in one process
  return std::make_unique<Box2dPlant<engine::PartitionedWorld>>(
      context, std::make_unique<engine::PartitionedWorld>(description, context.start_positions_m, noise_seed, options));
}

// "auto" or an integer in [1, PartitionedWorld::kMaxRegions].
ParameterSpec regionsParameter() {
  using P = Box2dPlantParams;
  ParameterSpec spec;
  spec.name = "physics-regions";
  spec.help = "Box2D worlds stepped in parallel: the arena cut into strips balanced by robot count (1 = one "
              "world; auto = one per " +
              std::to_string(engine::PartitionedWorld::kAutoRobotsPerRegion) +
              " robots, each strip at least 50 robot diameters wide: one world below twice that many robots, "
              "the same on any machine)";
  spec.allowed = "auto or an integer in [1, " + std::to_string(engine::PartitionedWorld::kMaxRegions) + "]";
  spec.parse = [allowed = spec.allowed](ScenarioConfig& c, const std::string& text) {
    const std::string value = trim(text);
    if (value == "auto") {
      c.params<P>().physics_regions = kAutoRegions;
      return;
    }
    try {
      c.params<P>().physics_regions =
          static_cast<int>(parseIntegerInRange(value, 1, engine::PartitionedWorld::kMaxRegions));
    } catch (const InputError&) {
      throw InputError("not auto or an integer in range; allowed: " + allowed);
    }
  };
  spec.format = [](const ScenarioConfig& c) {
    const int k = c.params<P>().physics_regions;
    return k == kAutoRegions ? quoteToml("auto") : std::to_string(k);
  };
  return spec;
}

}  // namespace

void registerBox2dPlant(PartRegistry& registry) {
  PlantRegistration r;
  r.name = "box2d";
  r.description = "disc robots with collisions (Box2D), each tracking its target with a PD controller";
  r.traits = PlantTraits{true, false, false};
  // The loop's state plus a body with its fixture, proxy and contacts. Peak RSS slope between 10,000
  // and 60,000 robots: 0.73 kB a robot sparse (area fraction 0.016), 1.12 kB at 0.4 (0.25
  // contacts a robot); a settled crowd has several contacts a robot, so the guard takes 1.5 kB.
  r.bytes_per_robot = 1500.0;
  using P = Box2dPlantParams;
  r.reads<Box2dSolverParams>();
  r.params<P>()
      .number("kp", "1/s", "PD tracker proportional gain", &P::kp_per_s, Range::positive())
      .number("kd", "", "PD tracker derivative gain", &P::kd, Range::between(0, 0.99))
      .number("max-accel", "m/s^2", "tracker force limit per unit mass", &P::max_accel_m_per_s2, Range::positive(true))
      .add(regionsParameter())
      .option("physics-ghosts",
              "with physics-regions >= 2, the copies of robots near a cut in the next strip: dynamic (pushed and "
              "pushing, the pair solved in both worlds) or kinematic (moving with the robot, not pushed)",
              &P::ghosts, "ghost mode",
              std::vector<std::pair<std::string, engine::GhostMode>>{{"dynamic", engine::GhostMode::Dynamic},
                                                                     {"kinematic", engine::GhostMode::Kinematic}});
  r.validate = [](const SectionCheck& check) {
    const P& p = check.params<P>();
    checkBox2dModel(check.model);
    control::validateGains(control::PdGains{p.kp_per_s, p.kd}, check.model.substep_s());
    checkNoiseSteps(check.model, p, p.physics_regions == kAutoRegions ? 1 : p.physics_regions);
    warnAboutSoftContacts(check.model, check.warnings);
  };
  r.build = buildBox2dPlant;
  registry.add(std::move(r));
}

}  // namespace swarm::scenario

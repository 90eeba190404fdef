// The model's core sections (swarm, arena, time, parts and model, target), their relations, and
// validateConfig, which checks a whole configuration through every section's and chosen part's hook.
#include <swarm/scenario/model.hpp>

#include <swarm/common/format.hpp>
#include <swarm/common/text.hpp>
#include <swarm/scenario/factory.hpp>
#include <swarm/scenario/registry.hpp>

#include <algorithm>
#include <cmath>
#include <unistd.h>

namespace swarm::scenario {
namespace {

double physicalMemoryBytes() {
  return static_cast<double>(::sysconf(_SC_PHYS_PAGES)) * static_cast<double>(::sysconf(_SC_PAGE_SIZE));
}

std::string formatGib(double bytes) { return formatWith("%.1f", bytes / (1024.0 * 1024.0 * 1024.0)); }

}  // namespace

void checkMemory(const std::string& what, double needed_bytes) {
  const double budget_bytes = 0.8 * physicalMemoryBytes();
  if (!(needed_bytes <= budget_bytes))
    throw InputError(what + " would need about " + formatGib(needed_bytes) + " GiB, more than 80% of this machine's " +
                     formatGib(physicalMemoryBytes()) + " GiB");
}

void checkRobotMemory(const std::string& plant_name, int robots) {
  checkMemory("robots = " + std::to_string(robots),
              PartRegistry::instance().plant(plant_name).bytes_per_robot * static_cast<double>(robots));
}

namespace {

// A parameter of a part the run does not use, set by hand to something else than its default, is
// almost always a mistake (--moving-blob-period with the relay schedule): named in a warning.
template <class Registration>
void warnAboutUnusedPart(const ScenarioConfig& config, const Registration& part, const char* kind,
                         const std::string& chosen, const char* flag, std::vector<std::string>& warnings) {
  if (part.name == chosen) return;
  static const ScenarioConfig defaults;
  for (const ParameterSpec& spec : part.parameters)
    if (config.set_by_user.count(spec.name) != 0 && spec.format(config) != spec.format(defaults))
      warnings.push_back(spec.name + " = " + spec.format(config) + " is a parameter of " + kind + " '" + part.name +
                         "', which this run does not use (" + flag + " = " + chosen + "): it has no effect; add --" +
                         flag + " " + part.name + " to use it");
}

// An arena side from 1 um to a million km: densities (robots / area), their squares and sums over
// the grid stay far inside double range.
constexpr Range kArenaSideRange{1e-6, 1e9, false, false, false};

}  // namespace

bool isRobotTypeB(int index, double fraction_b) {
  return std::floor((index + 1) * fraction_b + 0.5) > std::floor(index * fraction_b + 0.5);
}

int robotsOfTypeB(int robots, double fraction_b) { return static_cast<int>(std::floor(robots * fraction_b + 0.5)); }

bool ModelSpec::isTypeB(int index) const { return isRobotTypeB(index, fraction_b); }

control::TargetOptions ModelSpec::targetOptions(std::vector<std::string>* warnings) const {
  control::TargetOptions options;
  options.smoothing_m = target_smoothing_m;
  options.floor_fraction = target_floor_fraction;
  options.warnings = warnings;
  return options;
}

std::string offControlPeriod(const std::string& name, double time_s, double dt_s) {
  const double periods = time_s / dt_s;
  if (std::abs(periods - std::round(periods)) <= 1e-9 * std::max(1.0, periods)) return "";
  return name + " = " + formatDouble(time_s) + " s is not a multiple of dt = " + formatDouble(dt_s) +
         " s: it takes effect at the first control period at or after it (t = " + formatNumber(std::ceil(periods) * dt_s) +
         " s)";
}

std::int64_t ModelSpec::controlPeriods() const { return static_cast<std::int64_t>(std::llround(duration_s / dt_s)); }

void registerModelSections(PartRegistry& registry) {
  SectionRegistration swarm;
  swarm.heading = "swarm";
  swarm.params<SwarmParams>()
      .integer("robots", "", "number of robots N", &SwarmParams::robots, 1, 2'000'000'000)
      .number("radius", "m", "robot disc radius", &SwarmParams::radius_m, Range::positive())
      .number("mass", "kg", "robot mass", &SwarmParams::mass_kg, Range::positive())
      .text("initial", "initial distribution (target-spec grammar), or file:PATH (.npy or CSV, N x 2 positions in m)",
            &SwarmParams::initial,
            "a target spec such as uniform, two-blobs, ring, image:PATH, npy:PATH, csv:PATH, or file:PATH", false)
      .number("radius-b", "m", "radius of the second robot type (mixed swarms)", &SwarmParams::radius_b_m,
              Range::positive())
      .number("mass-b", "kg", "mass of the second robot type", &SwarmParams::mass_b_kg, Range::positive())
      .number("fraction-b", "", "fraction of robots of the second type (0 = one type)", &SwarmParams::fraction_b,
              Range::between(0, 1))
      .number("friction", "", "Coulomb friction coefficient of every contact (robot-robot, robot-wall)",
              &SwarmParams::friction, Range::between(0, 10))
      .number("restitution", "", "coefficient of restitution of every contact", &SwarmParams::restitution,
              Range::between(0, 1));
  registry.add(std::move(swarm));

  SectionRegistration arena;
  arena.heading = "arena";
  arena.params<ArenaParams>()
      .number("arena-width", "m", "arena extent in x", &ArenaParams::width_m, kArenaSideRange)
      .number("arena-height", "m", "arena extent in y", &ArenaParams::height_m, kArenaSideRange);
  registry.add(std::move(arena));

  SectionRegistration time;
  time.heading = "time";
  time.params<TimeParams>()
      .number("duration", "s", "simulated time", &TimeParams::duration_s, Range::positive())
      .number("dt", "s", "control period", &TimeParams::dt_s, Range::positive())
      .integer("substeps", "", "plant substeps per control period (the trackers' rate)", &TimeParams::substeps, 1, 1000)
      .add(seedParameter("seed", "random seed (same seed, same run)", sectionField(&TimeParams::seed)));
  registry.add(std::move(time));

  SectionRegistration model;
  model.heading = "parts and model";
  ParameterSpec plant = partNameParameter("plant", "robot dynamics (the plant sections below)",
                                          sectionField(&ModelParams::plant), "plant");
  plant.aliases = {"physics"};
  ParameterSpec grid;
  grid.name = "grid";
  grid.help = "density grid, G (square) or GxH cells";
  grid.allowed = "G or GxH with integers in [2, 4096]";
  grid.parse = [allowed = grid.allowed](ScenarioConfig& c, const std::string& text) {
    ModelParams& m = c.params<ModelParams>();
    std::tie(m.grid_nx, m.grid_ny) = parseIntegerPair(text, 2, 4096, allowed);
  };
  grid.format = [](const ScenarioConfig& c) {
    const ModelParams& m = c.params<ModelParams>();
    return quoteToml(std::to_string(m.grid_nx) + "x" + std::to_string(m.grid_ny));
  };
  model.params<ModelParams>()
      .add(std::move(plant))
      .add(partNameParameter("estimator", "density estimator (the estimator sections below)",
                             sectionField(&ModelParams::estimator), "estimator"))
      .add(partNameParameter("controller", "control law (the controller sections below)",
                             sectionField(&ModelParams::controller), "controller"))
      .add(partNameParameter("target-schedule", "how the target p_star moves in time (the target sections below)",
                             sectionField(&ModelParams::target_schedule), "target schedule"))
      .number("sigma", "m^2/s", "robot diffusion sigma (actuator noise)", &ModelParams::sigma_m2_per_s,
              Range::nonNegative())
      .add(std::move(grid))
      .number("max-speed", "m/s", "speed limit on velocity targets", &ModelParams::max_speed_m_per_s,
              Range::positive(true));
  registry.add(std::move(model));

  SectionRegistration target;
  target.heading = "target (every schedule's targets)";
  target.params<TargetParams>()
      .number("target-smoothing", "m", "Gaussian blur std applied to the target", &TargetParams::smoothing_m,
              Range::nonNegative())
      .number("target-floor", "", "target floor, as a fraction of the uniform density", &TargetParams::floor_fraction,
              Range{0, 1, true, false, false})
      .flag("feasible-target",
            "cap p_star at the hexagonal packing limit 0.9069 / (N pi r^2), excess mass water-filled into the other cells",
            &TargetParams::feasible);
  registry.add(std::move(target));
}

ModelSpec resolveModelSpec(const ScenarioConfig& config) {
  const SwarmParams& swarm = config.params<SwarmParams>();
  const ArenaParams& arena = config.params<ArenaParams>();
  const TimeParams& time = config.params<TimeParams>();
  const ModelParams& model = config.params<ModelParams>();
  const TargetParams& target = config.params<TargetParams>();
  const PartRegistry& registry = PartRegistry::instance();

  ModelSpec m;
  m.scenario = config.scenario;
  m.robots = swarm.robots;
  m.type_a = RobotType{swarm.radius_m, swarm.mass_kg};
  m.type_b = RobotType{swarm.radius_b_m, swarm.mass_b_kg};
  m.fraction_b = swarm.fraction_b;
  m.robots_b = robotsOfTypeB(swarm.robots, swarm.fraction_b);
  m.friction = swarm.friction;
  m.restitution = swarm.restitution;
  m.arena = engine::Arena{arena.width_m, arena.height_m};
  m.duration_s = time.duration_s;
  m.dt_s = time.dt_s;
  m.substeps = time.substeps;
  m.seed = time.seed;
  m.sigma_m2_per_s = model.sigma_m2_per_s;
  m.grid = control::Grid{model.grid_nx, model.grid_ny, arena.width_m, arena.height_m};
  m.max_speed_m_per_s = model.max_speed_m_per_s;
  m.target_smoothing_m = target.smoothing_m;
  m.target_floor_fraction = target.floor_fraction;
  m.feasible_target = target.feasible;
  m.parts = PartNames{model.plant, model.estimator, model.controller, model.target_schedule};
  // A config built in code may name a part that is not registered: InputError listing the registered ones.
  const PlantRegistration& plant = registry.plant(model.plant);
  m.plant_traits = plant.traits;
  registry.estimator(model.estimator);
  registry.controller(model.controller);
  registry.targetSchedule(model.target_schedule);

  const double min_extent = std::min(arena.width_m, arena.height_m);
  if (2.0 * swarm.radius_m >= min_extent)
    throw InputError("radius = " + formatDouble(swarm.radius_m) + " m: a robot's diameter must be smaller than the arena (" +
                     formatDouble(min_extent) + " m)");
  if (swarm.fraction_b > 0.0 && 2.0 * swarm.radius_b_m >= min_extent)
    throw InputError("radius-b = " + formatDouble(swarm.radius_b_m) +
                     " m: a robot's diameter must be smaller than the arena (" + formatDouble(min_extent) + " m)");
  if (time.dt_s > time.duration_s)
    throw InputError("dt = " + formatDouble(time.dt_s) + " s is longer than duration = " + formatDouble(time.duration_s) +
                     " s");
  // The run is a whole number of periods: a duration between two would quietly become one of them.
  if (const double periods = time.duration_s / time.dt_s;
      periods <= kMaxControlPeriods && std::abs(periods - std::round(periods)) > 1e-9 * std::max(1.0, periods))
    throw InputError("duration = " + formatDouble(time.duration_s) + " s is not a whole number of control periods (dt = " +
                     formatDouble(time.dt_s) + " s): the run would simulate " +
                     formatNumber(static_cast<double>(std::llround(periods)) * time.dt_s) + " s; use duration = " +
                     formatNumber(std::floor(periods) * time.dt_s) + " or " + formatNumber(std::ceil(periods) * time.dt_s) +
                     " s (or another dt)");
  if (!(time.duration_s / time.dt_s <= kMaxControlPeriods))
    throw InputError("duration = " + formatDouble(time.duration_s) + " s with dt = " + formatDouble(time.dt_s) + " s is " +
                     formatNumber(time.duration_s / time.dt_s) + " control periods, more than the " +
                     formatNumber(kMaxControlPeriods) + " (2^53) a run can count");
  // file:PATH holds positions, not a density: the factory reads it and names the file and row.
  if (swarm.initial.rfind("file:", 0) == 0) {
    if (swarm.initial.size() == 5) throw InputError("initial 'file:': no file given (file:PATH)");
  } else {
    control::TargetOptions initial_options;
    initial_options.parameter = "initial";
    control::checkTargetSpec(swarm.initial, initial_options);
  }
  checkRobotMemory(plant.name, swarm.robots);
  return m;
}

std::vector<std::string> validateConfig(const ScenarioConfig& config) {
  std::vector<std::string> warnings;
  const ModelSpec spec = resolveModelSpec(config);
  // Robots are counted in whole numbers: a fraction that rounds to none or to all is named.
  if (spec.fraction_b > 0.0 && (spec.robots_b == 0 || (spec.fraction_b < 1.0 && spec.robots_b == spec.robots)))
    warnings.push_back("fraction-b = " + formatDouble(spec.fraction_b) + " of " + std::to_string(spec.robots) +
                       " robots rounds to " + std::to_string(spec.robots_b) + " robots of the second type (round(N x "
                       "fraction)): the swarm has one type only");
  const PartRegistry& registry = PartRegistry::instance();
  // The chosen parts' own relations first (a bad bandwidth is named as the estimator's before the
  // evaluation's reference kernel meets the same grid), then the sections'.
  const auto check = [&](const auto& registration, const char* kind) {
    if (registration.validate)
      registration.validate(SectionCheck(SectionReader(config.sections, registration.readable(),
                                                       std::string(kind) + " '" + registration.name + "'"),
                                         spec, warnings));
  };
  check(registry.plant(spec.parts.plant), "plant");
  check(registry.estimator(spec.parts.estimator), "estimator");
  check(registry.controller(spec.parts.controller), "controller");
  check(registry.targetSchedule(spec.parts.target_schedule), "target schedule");
  for (const auto& behaviour : registry.behaviours()) check(behaviour, "behaviour");
  for (const SectionRegistration& section : registry.sections())
    if (section.validate && section.type)
      section.validate(SectionCheck(SectionReader(config.sections, {*section.type}, section.heading), spec, warnings));
  // The law against what the estimator and the plant give it: refused here, so that --print-config
  // and the batch tools' checks refuse it before anything runs, as the factory would.
  const ControllerRegistration& law = registry.controller(spec.parts.controller);
  const EstimatorRegistration& estimator = registry.estimator(spec.parts.estimator);
  checkControllerFits(law.traits, law.name, estimator.traits, estimator.name, spec.plant_traits, spec.parts.plant);
  for (const auto& p : registry.plants()) warnAboutUnusedPart(config, p, "plant", spec.parts.plant, "plant", warnings);
  for (const auto& e : registry.estimators())
    warnAboutUnusedPart(config, e, "estimator", spec.parts.estimator, "estimator", warnings);
  for (const auto& c : registry.controllers())
    warnAboutUnusedPart(config, c, "controller", spec.parts.controller, "controller", warnings);
  for (const auto& t : registry.targetSchedules())
    warnAboutUnusedPart(config, t, "target schedule", spec.parts.target_schedule, "target-schedule", warnings);
  return warnings;
}

}  // namespace swarm::scenario

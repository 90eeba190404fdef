// Parts by name: the registry that --plant, --estimator and --controller (and TOML keys and
// sweeps) choose from, with each part's own parameter section. A part is one file that defines
// its class and a registration; the built-in ones are listed in builtin_parts.cpp, a program's own
// are registered in its main() before the command line is parsed (examples/custom_controller).
#pragma once

#include <swarm/common/rng.hpp>
#include <swarm/scenario/config.hpp>
#include <swarm/scenario/parts.hpp>
#include <swarm/scenario/simulation.hpp>

#include <deque>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace swarm::scenario {

// A part's own parameters, bound to the members of its struct P (kept in ScenarioConfig::parts).
template <class P>
class ParameterSection {
 public:
  explicit ParameterSection(std::vector<ParameterSpec>& specs) : specs_(&specs) {}
  ParameterSection& number(std::string name, std::string unit, std::string help, double P::*member, Range range) {
    specs_->push_back(numberParameter(std::move(name), std::move(unit), std::move(help), partField(member), range));
    return *this;
  }
  ParameterSection& integer(std::string name, std::string unit, std::string help, int P::*member, long long lo,
                            long long hi) {
    specs_->push_back(integerParameter(std::move(name), std::move(unit), std::move(help), partField(member), lo, hi));
    return *this;
  }
  ParameterSection& text(std::string name, std::string help, std::string P::*member, std::string allowed,
                         bool may_be_empty) {
    specs_->push_back(textParameter(std::move(name), std::move(help), partField(member), std::move(allowed), may_be_empty));
    return *this;
  }
  ParameterSection& flag(std::string name, std::string help, bool P::*member) {
    specs_->push_back(switchParameter(std::move(name), std::move(help), partField(member)));
    return *this;
  }
  template <class Enum>
  ParameterSection& option(std::string name, std::string help, Enum P::*member, std::string noun,
                           std::vector<std::pair<std::string, Enum>> names) {
    specs_->push_back(enumParameter(std::move(name), std::move(help), partField(member), std::move(noun), std::move(names)));
    return *this;
  }
  // A spec built by hand (a custom parser), appended as it is.
  ParameterSection& add(ParameterSpec spec) {
    specs_->push_back(std::move(spec));
    return *this;
  }

 private:
  std::vector<ParameterSpec>* specs_;
};

// What a build function may read: the configuration (its own section and the core), the model the
// factory derived from it, and where to put warnings. Seeds of independent random streams come
// from streamSeed(tag), with a tag of the part's own, so adding a part never shifts another's.
struct PartBuildContext {
  const ScenarioConfig& config;
  const SimulationModel& model;
  std::vector<std::string>& warnings;
  const SwarmState* initial = nullptr;  // the robots as placed (null for parts built before the plant)
  std::uint64_t streamSeed(std::uint64_t tag) const { return config.seed ^ tag; }
};

// A plant also places the robots: its constructor writes the initial state (positions from the
// initial density with the placement stream; zero velocities and forces).
struct PlantBuildContext : PartBuildContext {
  const GridField& initial_density;  // ny x nx of the model grid, unnormalised, >= 0
  Rng& placement_rng;
  SwarmState& initial_state;
  // --initial file:PATH: the start positions (N x 2, checked by the factory); null = sample them.
  const PointArray* initial_positions = nullptr;
};

template <class Part, class Context = PartBuildContext>
struct PartRegistration {
  std::string name;         // what --plant / --estimator / --controller say
  std::string description;  // one line for --help and docs/config.md
  std::vector<ParameterSpec> parameters;  // its own section of the parameter table
  // Relations between its parameters and the core ones (throws InputError); appends warnings.
  // Runs when the part is chosen, in validateConfig (so --print-config checks it too).
  std::function<void(const ScenarioConfig&, std::vector<std::string>& warnings)> validate;
  std::function<std::unique_ptr<Part>(const Context&)> build;

  template <class P>
  ParameterSection<P> params() { return ParameterSection<P>(parameters); }
};

struct PlantRegistration : PartRegistration<Plant, PlantBuildContext> {
  bool bodies = true;              // robots have a size (packing warnings, contacts)
  double bytes_per_robot = 200.0;  // memory estimate for the check before allocation
};
using EstimatorRegistration = PartRegistration<DensityEstimator>;
using ControllerRegistration = PartRegistration<Controller>;

// Target schedules and behaviours are not chosen by one name: each says from the configuration
// whether it applies (a schedule: the first that applies, in registration order; behaviours: all).
struct TargetScheduleRegistration : PartRegistration<TargetSchedule> {
  std::function<bool(const ScenarioConfig&)> applies;
};
struct BehaviourRegistration : PartRegistration<Behaviour> {
  std::function<bool(const ScenarioConfig&, const SimulationModel&)> enabled;
};

class PartRegistry {
 public:
  // The process's registry, holding the built-in parts from the first call on.
  static PartRegistry& instance();

  // Adds a part. Its parameters join the table under "<kind> <name>". A name or parameter name that
  // is already taken is a ContractError (two parts cannot answer to one flag). Register parts before
  // parsing a command line; references returned earlier stay valid.
  void add(PlantRegistration registration);
  void add(EstimatorRegistration registration);
  void add(ControllerRegistration registration);
  void add(TargetScheduleRegistration registration);
  void add(BehaviourRegistration registration);

  const std::deque<PlantRegistration>& plants() const { return plants_; }
  const std::deque<EstimatorRegistration>& estimators() const { return estimators_; }
  const std::deque<ControllerRegistration>& controllers() const { return controllers_; }
  const std::deque<TargetScheduleRegistration>& targetSchedules() const { return schedules_; }
  const std::deque<BehaviourRegistration>& behaviours() const { return behaviours_; }

  // By name; throw InputError listing the registered names when unknown.
  const PlantRegistration& plant(const std::string& name) const;
  const EstimatorRegistration& estimator(const std::string& name) const;
  const ControllerRegistration& controller(const std::string& name) const;

  // The whole parameter table: core, then each part's section in registration order.
  const std::vector<const ParameterSpec*>& parameterTable() const { return table_; }

 private:
  PartRegistry();
  template <class Registration, class Registrations>
  void addPart(Registrations& registrations, Registration registration, const char* kind);
  void addParameters(std::vector<ParameterSpec>& specs, const std::string& section);
  void refreshChoices();  // the allowed names of plant / estimator / controller

  std::deque<ParameterSpec> core_;
  std::deque<ParameterSpec> part_specs_;
  std::vector<const ParameterSpec*> table_;
  std::deque<PlantRegistration> plants_;
  std::deque<EstimatorRegistration> estimators_;
  std::deque<ControllerRegistration> controllers_;
  std::deque<TargetScheduleRegistration> schedules_;
  std::deque<BehaviourRegistration> behaviours_;
};

// Shorthands for a program's own parts: PartRegistry::instance().add(...).
template <class Registration>
void registerPart(Registration registration) {
  PartRegistry::instance().add(std::move(registration));
}

// The built-in parts (builtin_parts.cpp), each defined in its own file under scenarios/parts/.
void registerBuiltinParts(PartRegistry& registry);

}  // namespace swarm::scenario

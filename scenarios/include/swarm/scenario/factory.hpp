// The factory's public entry points beyond Simulation's constructor, which builds a whole run: the
// model alone, and one part on a model (a law switched between periods, a part under test).
#pragma once

#include <swarm/scenario/config.hpp>
#include <swarm/scenario/parts.hpp>
#include <swarm/scenario/simulation.hpp>

#include <memory>
#include <string>
#include <vector>

namespace swarm::scenario {

// The model of a configuration without any part's state: validated, bodies, obstacles and their
// mask, the target at t = 0 and its packing check, the speed limit as configured.
std::unique_ptr<SimulationModel> buildModel(const ScenarioConfig& config, std::vector<std::string>& warnings);

// A registered controller built on a model from its own sections of `config` (state: the robots,
// where the law reads their start; may be null); hand it to Simulation::setController.
struct BuiltController {
  std::unique_ptr<Controller> controller;
  ControllerTraits traits;
  std::string name;
};
BuiltController buildController(const ScenarioConfig& config, const std::string& name, const SimulationModel& model,
                                const SwarmState* state, std::vector<std::string>& warnings);

// Refuses a law whose knowledge the run cannot give it: its own estimate without a distributed
// estimator, the central one with an estimator that keeps it for evaluation, headings on a plant
// without them (InputError saying why and what to choose).
void checkControllerFits(const ControllerTraits& law, const std::string& law_name, const EstimatorTraits& estimator,
                         const std::string& estimator_name, const PlantTraits& plant, const std::string& plant_name);

// The model's plant from its own sections, the robots starting at `start` (N x 2); writes the
// initial state.
std::unique_ptr<Plant> buildPlant(const ScenarioConfig& config, const SimulationModel& model, const PointArray& start,
                                  SwarmState& initial, std::vector<std::string>& warnings);

}  // namespace swarm::scenario

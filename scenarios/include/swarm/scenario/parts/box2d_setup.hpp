// What every Box2D plant (box2d, diff-drive) sets up alike: the solver's iterations, a section they
// share (each declares reads<Box2dSolverParams>()), and the world description with the actuator noise
// calibrated for the plant's tracker gain.
#pragma once

#include <swarm/engine/world.hpp>
#include <swarm/engine/world_description.hpp>
#include <swarm/scenario/registry.hpp>

namespace swarm::scenario {

struct Box2dSolverParams {
  int velocity_iterations = 8;
  int position_iterations = 3;
};

// The model's world with the noise (sigma, calibrated for a tracker of gain tracker_gain_per_s) and
// the solver settings, validated.
engine::WorldDescription box2dWorldDescription(const SimulationModel& model, const Box2dSolverParams& solver,
                                               double tracker_gain_per_s);

// The model's bodies, arena and substep against what Box2D simulates faithfully
// (engine::checkBox2dRange), from the scalars alone: the Box2D plants' validate hooks.
engine::Box2dBodyRange box2dBodyRange(const ModelSpec& model);
void checkBox2dModel(const ModelSpec& model);

void registerBox2dSolverSection(PartRegistry& registry);

}  // namespace swarm::scenario

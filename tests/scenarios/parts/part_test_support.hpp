// Building one part by name outside a Simulation, to test it from hand-written arrays through the
// same interface the loop uses.
#pragma once

#include <swarm/scenario/factory.hpp>
#include <swarm/scenario/registry.hpp>
#include <swarm/scenario/simulation.hpp>

#include <memory>
#include <string>
#include <vector>

namespace swarm::scenario::test {

// The configuration's model (grid, bodies, target); no plant, no robots placed.
struct PartBench {
  explicit PartBench(const ScenarioConfig& c) : config(c), owned(buildModel(c, warnings)), model(*owned) {}
  std::unique_ptr<Controller> controller() {
    return buildController(config, config.params<ModelParams>().controller, model, nullptr, warnings).controller;
  }
  ScenarioConfig config;
  std::vector<std::string> warnings;
  std::unique_ptr<SimulationModel> owned;
  SimulationModel& model;
};

// Records the stages a part marks.
struct RecordingTimer final : StageTimer {
  void finished(Stage stage) override { stages.push_back(stage); }
  void elapsed(Stage) override {}
  std::vector<Stage> stages;
};

// Runs a controller once on these arrays; returns the velocity targets (N x 2).
inline PointArray runController(Controller& controller, const control::Grid& grid, const PointArray& positions_m,
                                const GridField& p_hat, const GridField& p_star, double sigma_m2_per_s = 0.0005,
                                GridField* vx_out = nullptr, GridField* vy_out = nullptr) {
  SwarmState swarm;
  swarm.positions_m = positions_m;
  swarm.velocities_m_per_s = PointArray::Zero(positions_m.rows(), 2);
  swarm.forces_N = swarm.velocities_m_per_s;
  PointArray targets = PointArray::Zero(positions_m.rows(), 2);
  GridField vx = grid.zeros(), vy = grid.zeros();
  const LocalEstimates none;
  const ControlInput input{grid,    swarm, p_hat, none, p_star, 0.0, sigma_m2_per_s, std::numeric_limits<double>::infinity(),
                           nullptr, nullptr, static_cast<int>(positions_m.rows())};
  ControlOutput output{targets, vx, vy, std::nullopt};
  RecordingTimer timer;
  controller.compute(input, output, timer);
  if (vx_out) *vx_out = vx;
  if (vy_out) *vy_out = vy;
  return targets;
}

}  // namespace swarm::scenario::test

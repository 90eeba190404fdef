// Building one part by name outside a Simulation, to test it from hand-written arrays through the
// same interface the loop uses.
#pragma once

#include <swarm/control/bins.hpp>
#include <swarm/scenario/factory.hpp>
#include <swarm/scenario/outputs.hpp>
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

// Every part's summary.json keys of a simulation, as one JSON text (findJsonNumber reads them).
inline std::string partSummaries(const Simulation& simulation) {
  JsonObject summary;
  const std::vector<double> none;
  const RunHistory history{none, none};
  for (const PartOutputs* part : simulation.outputParts()) part->writeSummary(summary, history);
  return summary.str();
}

// The value of a part's metrics.csv column now (ContractError if no part has it).
inline double partMetric(const Simulation& simulation, const std::string& column) {
  for (const PartOutputs* part : simulation.outputParts()) {
    const std::vector<std::string> columns = part->metricColumns();
    std::vector<double> values(columns.size());
    part->metricValues(values.data());
    for (std::size_t k = 0; k < columns.size(); ++k)
      if (columns[k] == column) return values[k];
  }
  throw ContractError("no part has the column " + column);
}

// The Hellinger distance between these robots' histogram on bins x bins and the run's p* bin masses
// (the evaluation's metric, computed here from control/bins.hpp alone).
inline double binHellinger(const Simulation& simulation, const PointArray& positions_m, int bins) {
  const control::BinGrid grid(simulation.model().grid, bins, bins);
  Eigen::VectorXd theta, h;
  control::binMasses(grid, simulation.state().p_star, theta);
  control::binHistogram(grid, positions_m, h);
  return control::hellingerDistance(h, theta);
}

}  // namespace swarm::scenario::test

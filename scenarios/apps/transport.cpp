// The paper's experiment: N = 1024 robots from a uniform start to a two-blob target on a
// 1 m x 1 m arena, sigma = 0.0005 m^2/s, alpha = 0.03 m^2/s, h = 0.045 m, 64x64 grid, dt = 0.02 s.
#include <swarm/scenario/run.hpp>

int main(int argc, char** argv) {
  swarm::scenario::ScenarioDefinition transport;
  transport.name = "transport";
  transport.description = "mean-field feedback transport of a swarm to a target density (the paper's experiment)";
  return swarm::scenario::runScenarioMain(transport, argc, argv);
}

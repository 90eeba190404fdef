// Scale: 100,000 robots, the paper's experiment scaled (large_scaling.hpp, docs/scenarios.md):
// sqrt(N / 1024) = 9.88 m rounded to 10 m (area fraction 7.9%, paper 8.0%), h = 0.21 m = 2.7 cells
// of 128. Short by default, 2 substeps: a Box2D step of 100k moving bodies is slow even in strips.
#include "large_scaling.hpp"

int main(int argc, char** argv) {
  return swarm::scenario::runScaledPaperExperiment(
      {"large", "100,000 robots on a 10 m x 10 m arena (the paper's experiment, scaled)", 100000, 10.0, 128, 2.0, 2},
      argc, argv);
}

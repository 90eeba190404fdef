// Scale: 100,000 robots, the paper's experiment scaled (large_scaling.hpp, docs/scenarios.md):
// sqrt(N / 1024) = 9.88 m rounded to 10 m (area fraction 7.9%, paper 8.0%), h = 0.21 m = 2.7 cells
// of 128. Short by default. 4 substeps of 5 ms: the noise of 5 mm robots needs Box2D steps of at
// most 5 ms, which the strips take one a substep (2 substeps of 10 ms would need 2 steps each, the
// same physics cost, but only in one world).
#include "large_scaling.hpp"

int main(int argc, char** argv) {
  return swarm::scenario::runScaledPaperExperiment(
      {"large", "100,000 robots on a 10 m x 10 m arena (the paper's experiment, scaled)", 100000, 10.0, 128, 2.0, 4},
      argc, argv);
}

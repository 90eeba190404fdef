// Scale: 10,000 robots, the paper's experiment scaled as `large` (large_scaling.hpp,
// docs/scenarios.md): a 3.125 m arena (exactly sqrt(10,000 / 1024) m, area fraction 8.0%),
// h = 0.096 m = 2.7 cells of 88, the paper's 4 substeps, 10 s.
#include "large_scaling.hpp"

int main(int argc, char** argv) {
  return swarm::scenario::runScaledPaperExperiment(
      {"large10k", "10,000 robots on a 3.125 m x 3.125 m arena (the paper's experiment, scaled)", 10000, 3.125, 88,
       10.0, 4},
      argc, argv);
}

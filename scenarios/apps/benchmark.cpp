// benchmark: the density-control laws x plants x seeds (x one more axis) of a scenario, ranked on
// law-independent metrics, with report.md, report.csv, runs.csv and figures (docs/benchmark.md).
// The command lives in swarm_batch (swarm/scenario/benchmark.hpp), where its tests reach its parts.
#include <swarm/scenario/benchmark.hpp>

int main(int argc, char** argv) { return swarm::scenario::batch::benchmarkMain(argc, argv); }

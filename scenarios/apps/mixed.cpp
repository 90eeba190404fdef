// A heterogeneous swarm: a quarter of the robots have 1.6x the radius and 2.56x the mass (same
// areal density), mixed evenly over the indices and so at random in space. The discs cover 11%
// of the arena, so the two-blob peaks stay below the packing limit (about 0.85 of it).
#include <swarm/scenario/run.hpp>

int main(int argc, char** argv) {
  swarm::scenario::ScenarioDefinition mixed;
  mixed.name = "mixed";
  mixed.description = "transport of a swarm of two robot sizes and masses (radius-b, mass-b, fraction-b)";
  mixed.set_defaults = [](swarm::scenario::ScenarioConfig& c) {
    c.fraction_b = 0.25;
    c.radius_b_m = 0.008;
    c.mass_b_kg = 0.0256;
  };
  return swarm::scenario::runScenarioMain(mixed, argc, argv);
}

// The built-in scenarios: each executable's name, description and defaults (parameter = value, as
// on the command line), one list for the executables and the Python module.
#include <swarm/common/text.hpp>
#include <swarm/scenario/run.hpp>

#include <cmath>
#include <string>
#include <vector>

namespace swarm::scenario {
namespace {

// The paper's experiment scaled to N robots so that each robot sees the same neighbourhood
// (docs/scenarios.md, "large"): robot size and area fraction kept, so the arena side grows as
// sqrt(N / 1024); alpha grows with the side squared so the modes' decay rates alpha pi^2 / L^2 are
// the paper's; the bandwidth follows the 2-D Silverman rule h ~ L N^(-1/6); the grid keeps h at
// ~2.7 cells. Box2D in strips on every core (physics-regions = auto) when there is more than one.
ScenarioDefinition scaledPaperExperiment(const char* name, const char* description, int robots, double side_m,
                                         int grid, double duration_s, int substeps) {
  ScenarioDefinition definition;
  definition.name = name;
  definition.description = description;
  definition.defaults = {
      {"robots", std::to_string(robots)},
      {"arena-width", formatDouble(side_m)},
      {"arena-height", formatDouble(side_m)},
      {"alpha", formatDouble(0.03 * side_m * side_m)},
      {"bandwidth", formatDouble(0.045 * side_m * std::pow(robots / 1024.0, -1.0 / 6.0))},
      {"grid", std::to_string(grid)},
      {"target-smoothing", formatDouble(0.02 * side_m)},
      {"duration", formatDouble(duration_s)},
      {"substeps", std::to_string(substeps)},
      {"sample-interval", "0.1"},
      {"physics-regions", "auto"},
  };
  return definition;
}

std::vector<ScenarioDefinition> makeBuiltinScenarios() {
  std::vector<ScenarioDefinition> all;
  // The paper's experiment: N = 1024 robots from a uniform start to a two-blob target on a 1 m x 1 m
  // arena, sigma = 0.0005 m^2/s, alpha = 0.03 m^2/s, h = 0.045 m, 64x64 grid, dt = 0.02 s: the defaults.
  all.push_back({"transport", "mean-field feedback transport of a swarm to a target density (the paper's experiment)",
                 {}, {}, {}});
  // Crossing a wall: the swarm starts in the left fifth of the arena and is sent to the right fifth,
  // through a wall of boxes with three gaps (6 robot diameters); the target is masked by the obstacles.
  all.push_back({"obstacles", "transport across static obstacles (a gap wall by default), counting robots stuck on them",
                 {{"initial", "left"}, {"target", "right"}, {"obstacle-layout", "gap-wall"}, {"gap-width", "0.06"},
                  {"duration", "30"}},
                 {}, {}});
  // An infeasible target: two blobs whose peaks ask for ~2.5x the area discs of 1 cm can pack
  // (1024 discs cover 32% of the arena; the paper's areal density).
  all.push_back({"crowding",
                 "an infeasible target (denser than discs can pack), run as given and capped; writes compare.md",
                 {{"radius", "0.01"}, {"mass", "0.04"}, {"target", "two-blobs"}, {"duration", "20"}},
                 {}, {},
                 "each crowding run is two runs (uncapped/ and capped/) and a comparison, with no summary.json of its "
                 "own; sweep transport with crowding's parameters (radius = 0.01, mass = 0.04, duration = 20) and "
                 "feasible-target = [false, true] instead"});
  // A heterogeneous swarm: a quarter of the robots have 1.6x the radius and 2.56x the mass (same
  // areal density). The discs cover 11% of the arena, so the two-blob peaks stay below the packing limit.
  all.push_back({"mixed", "transport of a swarm of two robot sizes and masses (radius-b, mass-b, fraction-b)",
                 {{"fraction-b", "0.25"}, {"radius-b", "0.008"}, {"mass-b", "0.0256"}},
                 {}, {}});
  // Robustness to failures: 20% of the robots stop responding at t = 10 s.
  all.push_back({"failures", "transport while a fraction of the robots fails (fail-fraction, fail-time, fail-mode)",
                 {{"fail-fraction", "0.2"}, {"fail-time", "10"}, {"fail-mode", "obstacle"}, {"duration", "30"}},
                 {}, {}});
  // A time-varying target: two blobs, then a ring at 10 s, then a corner at 20 s (or another
  // schedule: --target-schedule moving-blob).
  all.push_back({"relay", "tracking a target that changes in time (target-schedule relay: targets = SPEC@T,...)",
                 {{"target-schedule", "relay"}, {"targets", "two-blobs@0,ring@10,corner@20"}, {"duration", "30"}},
                 {}, {}});
  // The swarm writes a word: 2000 robots on a 2 m x 1 m arena (the paper's area fraction, 8%); a finer
  // grid and bandwidth than the paper's resolve the letters' strokes.
  all.push_back({"spell", "the swarm forms a word (target text:WORD)",
                 {{"robots", "2000"}, {"arena-width", "2"}, {"arena-height", "1"}, {"grid", "128x64"},
                  {"bandwidth", "0.03"}, {"target", "text:SWARM"}, {"target-smoothing", "0.01"}, {"duration", "30"}},
                 {}, {}});
  // 100,000 robots: sqrt(N / 1024) = 9.88 m rounded to 10 m (area fraction 7.9%), h = 0.21 m = 2.7
  // cells of 128; short by default. 4 substeps of 5 ms: the noise of 5 mm robots needs Box2D steps of
  // at most 5 ms, which the strips take one a substep.
  all.push_back(scaledPaperExperiment("large", "100,000 robots on a 10 m x 10 m arena (the paper's experiment, scaled)",
                                      100000, 10.0, 128, 2.0, 4));
  // 10,000 robots: a 3.125 m arena (exactly sqrt(10,000 / 1024) m, area fraction 8.0%), h = 0.096 m =
  // 2.7 cells of 88, the paper's 4 substeps, 10 s.
  all.push_back(scaledPaperExperiment(
      "large10k", "10,000 robots on a 3.125 m x 3.125 m arena (the paper's experiment, scaled)", 10000, 3.125, 88, 10.0, 4));
  return all;
}

}  // namespace

const std::vector<ScenarioDefinition>& builtinScenarios() {
  static const std::vector<ScenarioDefinition> all = makeBuiltinScenarios();
  return all;
}

const ScenarioDefinition& builtinScenario(const std::string& name) {
  std::vector<std::string> names;
  for (const ScenarioDefinition& definition : builtinScenarios()) {
    if (definition.name == name) return definition;
    names.push_back(definition.name);
  }
  throw InputError("scenario '" + name + "' is not a built-in scenario; built-in: " + joinNames(names));
}

}  // namespace swarm::scenario

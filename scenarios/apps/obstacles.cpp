// Crossing a wall: the swarm starts in the left fifth of the arena and is sent to the right fifth,
// through a wall of boxes with three gaps (obstacle-layout = gap-wall; pillars and none also work).
// The target is masked by the obstacles; metrics.csv gains a `stuck` column (simulation.hpp).
#include <swarm/scenario/run.hpp>

int main(int argc, char** argv) {
  swarm::scenario::ScenarioDefinition obstacles;
  obstacles.name = "obstacles";
  obstacles.description = "transport across static obstacles (a gap wall by default), counting robots stuck on them";
  obstacles.set_defaults = [](swarm::scenario::ScenarioConfig& c) {
    c.initial = "left";
    c.target = "right";
    c.obstacle_layout = "gap-wall";
    c.gap_width_m = 0.06;  // 6 robot diameters
    c.duration_s = 30.0;
  };
  return swarm::scenario::runScenarioMain(obstacles, argc, argv);
}

// The Box2D plants' shared set-up: the solver section and the noisy world description.
#include <swarm/scenario/parts/box2d_setup.hpp>

#include <algorithm>
#include <utility>

namespace swarm::scenario {

engine::WorldDescription box2dWorldDescription(const SimulationModel& model, const Box2dSolverParams& solver,
                                               double tracker_gain_per_s) {
  engine::WorldDescription description = model.world;
  description.noise = engine::ActuatorNoise{model.sigma_m2_per_s, tracker_gain_per_s};
  description.solver = engine::SolverSettings{solver.velocity_iterations, solver.position_iterations};
  engine::validateDescription(description);
  return description;
}

engine::Box2dBodyRange box2dBodyRange(const ModelSpec& m) {
  const int robots_b = m.robots_b, robots_a = m.robots - m.robots_b;
  const RobotType& small = m.type_a.radius_m <= m.type_b.radius_m ? m.type_a : m.type_b;
  const RobotType& large = &small == &m.type_a ? m.type_b : m.type_a;
  const int small_count = &small == &m.type_a ? robots_a : robots_b;
  // The k-th smallest radius, and the median as engine/ takes it (of the sorted radii).
  const auto radius = [&](int k) { return k < small_count ? small.radius_m : large.radius_m; };
  engine::Box2dBodyRange range;
  range.median_radius_m = m.robots % 2 == 1 ? radius(m.robots / 2) : 0.5 * (radius(m.robots / 2 - 1) + radius(m.robots / 2));
  bool first = true;
  for (const auto& [type, count] : {std::pair{&m.type_a, robots_a}, std::pair{&m.type_b, robots_b}}) {
    if (count == 0) continue;
    range.min_radius_m = first ? type->radius_m : std::min(range.min_radius_m, type->radius_m);
    range.max_radius_m = first ? type->radius_m : std::max(range.max_radius_m, type->radius_m);
    range.min_mass_kg = first ? type->mass_kg : std::min(range.min_mass_kg, type->mass_kg);
    range.max_mass_kg = first ? type->mass_kg : std::max(range.max_mass_kg, type->mass_kg);
    first = false;
  }
  return range;
}

void checkBox2dModel(const ModelSpec& m) { engine::checkBox2dRange(m.arena, box2dBodyRange(m), m.substep_s()); }

void registerBox2dSolverSection(PartRegistry& registry) {
  SectionRegistration section;
  section.heading = "Box2D solver (plants box2d, diff-drive)";
  section.params<Box2dSolverParams>()
      .integer("velocity-iterations", "", "Box2D velocity iterations", &Box2dSolverParams::velocity_iterations, 1, 100)
      .integer("position-iterations", "", "Box2D position iterations", &Box2dSolverParams::position_iterations, 1, 100);
  registry.add(std::move(section));
}

}  // namespace swarm::scenario

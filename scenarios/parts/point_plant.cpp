// plant ideal: the paper's own model, point robots dX = v dt + sqrt(2 sigma) dB with reflecting
// walls (engine::PointWorld). No size, no collisions, no tracker: a robot moves with its target.
#include <swarm/engine/world.hpp>
#include <swarm/scenario/builtin_parts.hpp>
#include <swarm/scenario/registry.hpp>
#include <swarm/scenario/simulation.hpp>

#include <memory>

namespace swarm::scenario {
namespace {

class PointPlant final : public Plant {
 public:
  explicit PointPlant(const PlantBuildContext& context) {
    const SimulationModel& m = context.model;
    const PointArray start =
        context.initial_positions
            ? *context.initial_positions
            : samplePointsFromGrid(m.grid, context.initial_density, context.config.robots, context.placement_rng);
    world_ = std::make_unique<engine::PointWorld>(m.world.arena, start, context.config.sigma_m2_per_s,
                                                  context.streamSeed(kActuatorNoiseStream));
    context.initial_state.positions_m = world_->positions();
    if (!m.world.obstacles.empty())
      context.warnings.push_back("plant 'ideal' ignores obstacles: point robots pass through them (the target "
                                 "still avoids them; the box2d plant collides with them)");
  }

  PlantTraits traits() const override { return PlantTraits{false, true, false}; }

  // In place on the state's positions, velocities written in the same pass (16 MB a period at 1M
  // robots that a copy out would add).
  void step(const PointArray& velocity_targets_m_per_s, double dt_s, SwarmState& state, StageTimer& timer) override {
    world_->step(velocity_targets_m_per_s, dt_s, state.positions_m, state.velocities_m_per_s);
    timer.finished(Stage::Physics);
  }

  void freezeRobot(int index) override { world_->freezeRobot(index); }

 private:
  std::unique_ptr<engine::PointWorld> world_;
};

}  // namespace

void registerPointPlant(PartRegistry& registry) {
  PlantRegistration r;
  r.name = "ideal";
  r.description = "the paper's point robots: X += v dt + sqrt(2 sigma dt) N(0, I), reflecting walls, no collisions";
  r.bodies = false;
  r.bytes_per_robot = 200.0;
  r.build = [](const PlantBuildContext& context) { return std::make_unique<PointPlant>(context); };
  registry.add(std::move(r));
}

}  // namespace swarm::scenario

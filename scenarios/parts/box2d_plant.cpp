// plant box2d: disc robots in Box2D, each following its velocity target with a PD tracker. The
// actuator noise is a force disturbance calibrated with the tracker's kp (docs/engine.md), so the
// tracker and the noise live here together.
#include <swarm/control/pd_tracker.hpp>
#include <swarm/engine/placement.hpp>
#include <swarm/engine/world.hpp>
#include <swarm/scenario/builtin_parts.hpp>
#include <swarm/scenario/registry.hpp>
#include <swarm/scenario/simulation.hpp>

#include <algorithm>
#include <memory>

namespace swarm::scenario {
namespace {

class Box2dPlant final : public Plant {
 public:
  explicit Box2dPlant(const PlantBuildContext& context) {
    const ScenarioConfig& c = context.config;
    const SimulationModel& m = context.model;
    const Box2dPlantParams& p = c.params<Box2dPlantParams>();
    gains_ = control::PdGains{p.kp_per_s, p.kd};
    control::validateGains(gains_, c.substepSeconds());
    engine::WorldDescription description = m.world;
    description.noise = engine::ActuatorNoise{c.sigma_m2_per_s, p.kp_per_s};
    description.solver = engine::SolverSettings{c.velocity_iterations, c.position_iterations};
    engine::validateDescription(description);

    const control::Grid& grid = m.grid;
    const GridField& density = context.initial_density;
    const engine::PlacementDensity placement = [&grid, &density](const Vec2& q) {
      const int ix = std::clamp(static_cast<int>(q.x() / grid.dx()), 0, grid.nx - 1);
      const int iy = std::clamp(static_cast<int>(q.y() / grid.dy()), 0, grid.ny - 1);
      return density(iy, ix);
    };
    const PointArray start = context.initial_positions
                                 ? *context.initial_positions
                                 : engine::sampleRobotPositions(description, placement, context.placement_rng);
    world_ = std::make_unique<engine::World>(description, start, context.streamSeed(kActuatorNoiseStream));
    mass_kg_ = m.mass_kg;
    max_force_N_ = m.mass_kg * p.max_accel_m_per_s2;
    substeps_ = c.substeps;
    substep_s_ = c.substepSeconds();
    tracker_.reset(world_->robotCount());
    context.initial_state.positions_m = world_->positions();
  }

  PlantTraits traits() const override { return PlantTraits{true, false, false}; }

  void step(const PointArray& velocity_targets_m_per_s, double /*dt_s*/, SwarmState& state, StageTimer& timer) override {
    for (int sub = 0; sub < substeps_; ++sub) {
      control::computeTrackerForces(gains_, mass_kg_, max_force_N_, velocity_targets_m_per_s, world_->velocities(),
                                    substep_s_, tracker_, state.forces_N);
      timer.finished(Stage::Tracker);
      world_->step(state.forces_N, substep_s_, 1);
      timer.elapsed(Stage::Physics);
    }
    state.positions_m = world_->positions();
    state.velocities_m_per_s = world_->velocities();
    timer.finished(Stage::Physics);
  }

  void freezeRobot(int index) override { world_->freezeRobot(index); }
  engine::ContactStats contacts() const override { return world_->contacts(); }
  // Half of the speed at which one substep reaches Box2D's translation limit: room for the noise.
  double maxCommandSpeed_m_per_s() const override { return 0.5 * world_->maxSafeSpeed(substep_s_); }
  std::string maxCommandSpeedReason() const override {
    return "faster robots would exceed Box2D's per-substep translation limit (raise substeps to allow more)";
  }
  double engineStepSeconds() const override { return world_->box2dStepSeconds(); }

  const ScalarArray& maxForces() const { return max_force_N_; }

 private:
  std::unique_ptr<engine::World> world_;
  control::PdGains gains_;
  control::PdTrackerState tracker_;
  ScalarArray mass_kg_, max_force_N_;
  int substeps_ = 1;
  double substep_s_ = 0.0;
};

}  // namespace

void registerBox2dPlant(PartRegistry& registry) {
  PlantRegistration r;
  r.name = "box2d";
  r.description = "disc robots with collisions (Box2D), each tracking its target with a PD controller";
  r.bodies = true;
  r.bytes_per_robot = 1200.0;  // the loop's state plus a body with its fixture, proxy and contacts
  using P = Box2dPlantParams;
  r.params<P>()
      .number("kp", "1/s", "PD tracker proportional gain", &P::kp_per_s, Range::positive())
      .number("kd", "", "PD tracker derivative gain", &P::kd, Range::between(0, 0.99))
      .number("max-accel", "m/s^2", "tracker force limit per unit mass", &P::max_accel_m_per_s2, Range::positive(true));
  r.validate = [](const ScenarioConfig& c, std::vector<std::string>&) {
    const P& p = c.params<P>();
    control::validateGains(control::PdGains{p.kp_per_s, p.kd}, c.substepSeconds());
  };
  r.build = [](const PlantBuildContext& context) { return std::make_unique<Box2dPlant>(context); };
  registry.add(std::move(r));
}

}  // namespace swarm::scenario

// plant diff-drive: disc robots in Box2D that rotate and drive on two wheels (engine::DiffDriveWorld),
// each turning its velocity target into wheel speeds with a tracking law (control/diff_drive_tracking.hpp),
// every substep. The wheel noise is calibrated with the wheel servo (docs/engine.md), so both live here.
#include <swarm/control/diff_drive_tracking.hpp>
#include <swarm/engine/diff_drive_world.hpp>
#include <swarm/engine/placement.hpp>
#include <swarm/scenario/outputs.hpp>
#include <swarm/scenario/parts/box2d_setup.hpp>
#include <swarm/scenario/registry.hpp>

#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>

namespace swarm::scenario {
namespace {

// plant diff-drive's own parameters.
struct DiffDrivePlantParams {
  control::DiffDriveLaw law = control::DiffDriveLaw::Offset;
  double track_m = 0.008;                    // wheel separation, <= the robot's diameter
  double wheel_gain_per_s = 20.0;            // wheel speed servo bandwidth (as box2d's kp)
  double max_wheel_speed_m_per_s = 0.5;      // inf allowed
  double max_accel_m_per_s2 = 50.0;          // per-wheel force limit / (m/2), inf allowed
  double max_lateral_force_N = 0.25;         // per wheel, inf allowed
  double deadband_m_per_s = 1e-3;            // slower targets: wheels stopped
  double offset_m = 0.004;                   // law offset
  double heading_gain_per_s = 20.0;          // law turn
  bool allow_reverse = false;                // laws offset and turn
  double kilobot_speed_m_per_s = 0.01;       // law kilobot
  double kilobot_turn_rate_rad_per_s = 2.0;  // law kilobot
  double kilobot_tolerance_rad = 0.3;        // law kilobot
};

constexpr std::uint64_t kHeadingStream = 0x68656164ull;  // initial headings

control::DiffDriveTracking trackingOf(const DiffDrivePlantParams& p) {
  control::DiffDriveTracking t;
  t.law = p.law;
  t.track_m = p.track_m;
  t.max_wheel_speed_m_per_s = p.max_wheel_speed_m_per_s;
  t.deadband_m_per_s = p.deadband_m_per_s;
  t.offset_m = p.offset_m;
  t.heading_gain_per_s = p.heading_gain_per_s;
  t.allow_reverse = p.allow_reverse;
  t.kilobot_speed_m_per_s = p.kilobot_speed_m_per_s;
  t.kilobot_turn_rate_rad_per_s = p.kilobot_turn_rate_rad_per_s;
  t.kilobot_tolerance_rad = p.kilobot_tolerance_rad;
  return t;
}

engine::WheelModel wheelsOf(const DiffDrivePlantParams& p, double substep_s) {
  return engine::WheelModel{p.track_m, p.wheel_gain_per_s, p.max_accel_m_per_s2, p.max_lateral_force_N, substep_s};
}

class DiffDrivePlant final : public Plant {
 public:
  explicit DiffDrivePlant(const PlantBuildContext& context) {
    const SimulationModel& m = context.model;
    const DiffDrivePlantParams& p = context.params<DiffDrivePlantParams>();
    tracking_ = trackingOf(p);
    control::validateTracking(tracking_);
    const engine::WorldDescription description =
        box2dWorldDescription(m, context.params<Box2dSolverParams>(), p.wheel_gain_per_s);
    const PointArray& start = context.start_positions_m;
    const int n = static_cast<int>(start.rows());
    Rng heading_rng(context.streamSeed(kHeadingStream));
    ScalarArray headings(n);
    for (int i = 0; i < n; ++i) headings(i) = (2.0 * heading_rng.uniform() - 1.0) * std::numbers::pi;
    world_ = std::make_unique<engine::DiffDriveWorld>(description, wheelsOf(p, m.substep_s()), start, headings,
                                                      context.streamSeed(kActuatorNoiseStream));
    const double noise = world_->noiseStd(0);
    const double turn = engine::wheelNoiseTurnPerSubstep(noise * noise, wheelsOf(p, m.substep_s()), m.radius_m(0));
    if (turn > engine::kWheelNoiseCalibratedTurnRad) {
      char turn_text[32];
      std::snprintf(turn_text, sizeof turn_text, "%.2f", turn);
      context.warnings.push_back("plant diff-drive: at sigma " + formatDouble(m.sigma_m2_per_s) +
                                 " the wheel noise turns a robot by " + turn_text +
                                 " rad per substep, beyond the calibrated range (" + formatDouble(engine::kWheelNoiseCalibratedTurnRad) +
                                 "): free robots will not "
                                 "diffuse at sigma (docs/engine.md; more substeps, a wider track or a smaller sigma)");
    }
    substeps_ = m.substeps;
    wheels_.setZero(n, 2);
    frozen_.assign(static_cast<std::size_t>(n), 0);
    tracker_.reset(n);
    context.initial_state.positions_m = world_->positions();
    context.initial_state.headings_rad = world_->headings();
  }

  void step(const PointArray& targets, double /*dt_s*/, SwarmState& state, StageTimer& timer) override {
    int limited = 0;
    for (int sub = 0; sub < substeps_; ++sub) {
      limited += control::computeWheelSpeeds(tracking_, targets, world_->headingDirections(), &frozen_, tracker_, wheels_);
      timer.finished(Stage::Tracker);
      world_->step(wheels_, 1);
      timer.elapsed(Stage::Physics);
    }
    state.positions_m = world_->positions();
    state.velocities_m_per_s = world_->velocities();
    state.headings_rad = world_->headings();
    state.forces_N = world_->wheelForces();
    heading_error_rad_ = control::meanHeadingError(targets, state.headings_rad, tracking_.deadband_m_per_s);
    wheel_limited_ = static_cast<double>(limited) / (static_cast<double>(substeps_) * world_->robotCount());
    heading_error_sum_ += heading_error_rad_;
    wheel_limited_sum_ += wheel_limited_;
    ++periods_;
    timer.finished(Stage::Physics);
  }

  void freezeRobot(int index) override {
    world_->freezeRobot(index);
    frozen_[static_cast<std::size_t>(index)] = 1;
  }
  engine::ContactStats contacts() const override { return world_->contacts(); }
  double maxCommandSpeed_m_per_s() const override { return 0.5 * world_->maxSafeSpeed(); }
  std::string maxCommandSpeedReason() const override {
    return "faster robots would exceed Box2D's per-substep translation limit (raise substeps to allow more)";
  }
  double engineStepSeconds() const override { return world_->box2dStepSeconds(); }

  std::vector<std::string> metricColumns() const override { return {"heading_error", "wheel_limited", "sliding"}; }
  void metricValues(double* values) const override {
    values[0] = heading_error_rad_;
    values[1] = wheel_limited_;
    values[2] = static_cast<double>(world_->slidingCount()) / world_->robotCount();  // last substep
  }
  void writeSummary(JsonObject& summary, const RunHistory& /*history*/) const override {
    JsonObject plant;
    const double periods = periods_ > 0 ? periods_ : 1;
    plant.add("heading_error_mean_rad", heading_error_sum_ / periods)
        .add("heading_error_final_rad", heading_error_rad_)
        .add("wheel_limited_fraction_mean", wheel_limited_sum_ / periods)
        .add("wheel_noise_std_m_per_s", world_->noiseStd(0));
    summary.add("diff_drive", plant);
  }

 private:
  std::unique_ptr<engine::DiffDriveWorld> world_;
  control::DiffDriveTracking tracking_;
  control::DiffDriveTrackerState tracker_;
  PointArray wheels_;
  std::vector<char> frozen_;
  int substeps_ = 1;
  double heading_error_rad_ = 0.0, wheel_limited_ = 0.0;
  double heading_error_sum_ = 0.0, wheel_limited_sum_ = 0.0;
  long periods_ = 0;
};

}  // namespace

void registerDiffDrivePlant(PartRegistry& registry) {
  PlantRegistration r;
  r.name = "diff-drive";
  r.description = "differential-drive disc robots with collisions (Box2D): two wheels with sideways friction, a "
                  "tracking law from velocity target to wheel speeds";
  r.traits = PlantTraits{true, false, true};
  r.bytes_per_robot = 1300.0;  // as box2d, plus wheel commands and the tracker's state
  using P = DiffDrivePlantParams;
  r.reads<Box2dSolverParams>();
  r.params<P>()
      .option("dd-law",
              "offset: feedback linearisation of a point dd-offset ahead of the axle; turn: turn toward the target "
              "(dd-heading-gain), drive with |v| cos(error); kilobot: turn in place until aligned, then a fixed speed",
              &P::law, "law",
              {{"offset", control::DiffDriveLaw::Offset},
               {"turn", control::DiffDriveLaw::TurnThenDrive},
               {"kilobot", control::DiffDriveLaw::Kilobot}})
      .number("dd-track", "m", "distance between the two wheels (at most the robot's diameter)", &P::track_m,
              Range::positive())
      .number("dd-wheel-gain", "1/s", "wheel speed servo bandwidth (also calibrates the wheel noise)",
              &P::wheel_gain_per_s, Range::positive())
      .number("dd-max-wheel-speed", "m/s", "wheel speed limit (both wheels scaled together)",
              &P::max_wheel_speed_m_per_s, Range::positive(true))
      .number("dd-max-accel", "m/s^2", "wheel force limit per half of the robot's mass", &P::max_accel_m_per_s2,
              Range::positive(true))
      .number("dd-max-lateral-force", "N", "sideways friction limit per wheel; beyond it the robot slides",
              &P::max_lateral_force_N, Range::positive(true))
      .number("dd-deadband", "m/s", "targets slower than this stop the wheels", &P::deadband_m_per_s,
              Range::nonNegative())
      .number("dd-offset", "m", "law offset: distance of the tracked point ahead of the axle", &P::offset_m,
              Range::positive())
      .number("dd-heading-gain", "1/s", "law turn: turn rate per radian of heading error", &P::heading_gain_per_s,
              Range::positive())
      .flag("dd-reverse", "laws offset and turn: drive backwards toward a target behind", &P::allow_reverse)
      .number("dd-kilobot-speed", "m/s", "law kilobot: forward speed when aligned", &P::kilobot_speed_m_per_s,
              Range::positive())
      .number("dd-kilobot-turn-rate", "rad/s", "law kilobot: turn-in-place rate", &P::kilobot_turn_rate_rad_per_s,
              Range::positive())
      .number("dd-kilobot-tolerance", "rad", "law kilobot: aligned within this heading error",
              &P::kilobot_tolerance_rad, Range{0, std::numbers::pi, true, true, false});
  r.validate = [](const SectionCheck& check) {
    try {
      const P& p = check.params<P>();
      const ModelSpec& m = check.model;
      checkBox2dModel(m);
      control::validateTracking(trackingOf(p));
      engine::WorldDescription bodies;
      bodies.robots.push_back(engine::RobotBody{m.type_a.radius_m, m.type_a.mass_kg, m.friction, m.restitution});
      if (m.fraction_b > 0.0)
        bodies.robots.push_back(engine::RobotBody{m.type_b.radius_m, m.type_b.mass_kg, m.friction, m.restitution});
      const engine::WheelModel wheels = wheelsOf(p, m.substep_s());
      engine::validateWheelModel(wheels, bodies);
      for (const auto& body : bodies.robots) engine::wheelNoiseStd(m.sigma_m2_per_s, wheels, body.radius_m);
    } catch (const InputError& e) {
      throw InputError(std::string("plant diff-drive: ") + e.what() + " (the dd-* parameters, substeps, radius, sigma)");
    }
  };
  r.build = [](const PlantBuildContext& context) { return std::make_unique<DiffDrivePlant>(context); };
  registry.add(std::move(r));
}

}  // namespace swarm::scenario

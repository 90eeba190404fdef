#include "box2d_bodies.hpp"
#include "internal.hpp"

#include <swarm/engine/placement.hpp>
#include <swarm/engine/world.hpp>

#include <box2d/box2d.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <vector>

// Box2D 2.4.1 times every island it solves with gettimeofday (b2Island::Solve: six calls per
// island, and every free robot is its own island): at N = 1,024 that was 25% of a b2World::Step
// on this machine (perf, docs/performance.md), for a profile nothing here reads. These
// definitions interpose on the shared library's exported b2Timer (its calls go through the PLT),
// so Box2D's internal timers cost nothing; World::step times each b2World::Step itself. If a
// Box2D build binds its timers internally this is silently inert (only slower):
// World::box2dInternalTimersDisabled() reports which.
b2Timer::b2Timer() : m_start_sec(0), m_start_usec(0) {}
void b2Timer::Reset() {}
float b2Timer::GetMilliseconds() const { return 0.0f; }

namespace swarm::engine {

struct World::Impl {
  Impl(const WorldDescription& d, std::uint64_t noise_seed)
      : description(d), frame(d), scale(frame.scale), world(b2Vec2(0.0f, 0.0f)), rng(noise_seed) {}

  void buildRobots(const PointArray& initial_positions_m);
  void copyOut();
  void updateContacts();

  WorldDescription description;
  detail::InternalFrame frame;
  double scale;  // Box2D units per metre
  b2World world;
  b2Body* statics = nullptr;
  std::vector<b2Body*> robots;
  std::vector<double> noise_gain_kg_per_s;  // m * kp: force std = gain * sqrt(2 sigma / h)
  std::vector<char> frozen;
  Rng rng;
  PointArray positions_m;
  PointArray velocities_m_per_s;
  ContactStats contacts;
  bool contacts_stale = false;  // contact stats are gathered when asked, not after every step
  double box2d_step_s = 0.0;  // wall time inside b2World::Step, summed over every call
};

void World::Impl::buildRobots(const PointArray& initial_positions_m) {
  const int n = static_cast<int>(description.robots.size());
  robots.reserve(n);
  noise_gain_kg_per_s.reserve(n);
  frozen.assign(n, 0);
  for (int i = 0; i < n; ++i) {
    const RobotBody& body = description.robots[i];
    robots.push_back(detail::createRobotBody(world, body, frame.toInternal(initial_positions_m.row(i).transpose()), frame));
    noise_gain_kg_per_s.push_back(body.mass_kg * description.noise.tracker_gain_per_s);
  }
  positions_m.setZero(n, 2);
  velocities_m_per_s.setZero(n, 2);
}

void World::Impl::copyOut() {
  detail::copyBodiesOut(robots, frame, positions_m, velocities_m_per_s);
  contacts_stale = true;
}

void World::Impl::updateContacts() {
  contacts = detail::gatherContacts(world, frame);
  contacts_stale = false;
}

World::World(const WorldDescription& description, const PointArray& initial_positions_m,
             std::uint64_t noise_seed) {
  checkRobotPositions(description, initial_positions_m);  // validates the description too
  checkBox2dRange(description);
  impl_ = std::make_unique<Impl>(description, noise_seed);
  impl_->world.SetAllowSleeping(false);
  impl_->statics = detail::buildStatics(impl_->world, description, impl_->frame);
  impl_->buildRobots(initial_positions_m);
  impl_->copyOut();
}

World::~World() = default;

int World::robotCount() const { return static_cast<int>(impl_->robots.size()); }

const WorldDescription& World::description() const { return impl_->description; }

void World::step(const PointArray& forces_N, double substep_s, int substeps, const PhaseStopCheck* stop) {
  Impl& w = *impl_;
  const int n = robotCount();
  if (forces_N.rows() != n)
    throw ContractError("World::step forces_N: " + std::to_string(forces_N.rows()) + " rows, need " +
                        std::to_string(n));
  if (!std::isfinite(substep_s) || substep_s <= 0.0)
    throw ContractError("World::step substep_s = " + formatNumber(substep_s) + " s: must be finite and > 0");
  if (substeps < 0)
    throw ContractError("World::step substeps = " + std::to_string(substeps) + ": must be >= 0");

  const double sigma = w.description.noise.sigma_m2_per_s;
  // Each substep in `parts` Box2D steps, each with its own noise draw (white noise over the shorter
  // step), so Box2D's per-step translation clamp never cuts the noise (box2dStepsPerSubstep).
  const int parts = box2dStepsPerSubstep(substep_s);
  const double step_s = substep_s / parts;
  const double noise_per_gain = std::sqrt(2.0 * sigma / step_s);  // m/s
  const float h = static_cast<float>(step_s);
  for (int s = 0; s < substeps * parts; ++s) {
    if (stop != nullptr && s > 0) stop->throwIfDue();  // one Box2D step of 10^5 small robots takes seconds
    for (int i = 0; i < n; ++i) {
      if (w.frozen[i]) continue;
      double fx = forces_N(i, 0);
      double fy = forces_N(i, 1);
      if (sigma > 0.0) {
        const double noise_std_N = w.noise_gain_kg_per_s[i] * noise_per_gain;
        fx += noise_std_N * w.rng.normal();
        fy += noise_std_N * w.rng.normal();
      }
      // Box2D clears forces after every Step, so the held force is applied each substep.
      w.robots[i]->ApplyForceToCenter(
          b2Vec2(static_cast<float>(fx * w.scale), static_cast<float>(fy * w.scale)), false);
    }
    const auto start = std::chrono::steady_clock::now();
    w.world.Step(h, w.description.solver.velocity_iterations,
                 w.description.solver.position_iterations);
    w.box2d_step_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  w.copyOut();
}

const PointArray& World::positions() const { return impl_->positions_m; }
const PointArray& World::velocities() const { return impl_->velocities_m_per_s; }
const ContactStats& World::contacts() const {
  if (impl_->contacts_stale) impl_->updateContacts();  // a cache: the first call after a step fills it
  return impl_->contacts;
}
double World::box2dStepSeconds() const { return impl_->box2d_step_s; }

bool World::box2dInternalTimersDisabled() {
  b2Timer timer;
  volatile double sink = 0.0;  // some work, so a real timer would read > 0
  for (int i = 0; i < 200000; ++i) sink = sink + std::sqrt(static_cast<double>(i));
  return timer.GetMilliseconds() == 0.0f;
}

void World::freezeRobot(int index) {
  if (index < 0 || index >= robotCount())
    throw ContractError("World::freezeRobot index " + std::to_string(index) + ": need 0 to " +
                     std::to_string(robotCount() - 1));
  if (impl_->frozen[index]) return;
  // Changing the body type destroys its contacts: take the stats of the step first, so contacts()
  // reports the last step whenever it is asked.
  if (impl_->contacts_stale) impl_->updateContacts();
  impl_->frozen[index] = 1;
  impl_->robots[index]->SetType(b2_staticBody);  // zeroes its velocity, keeps its position
  impl_->velocities_m_per_s.row(index).setZero();
}

bool World::isFrozen(int index) const {
  return index >= 0 && index < robotCount() && impl_->frozen[index] != 0;
}

double World::maxSafeSpeed(double substep_s) const {
  return b2_maxTranslation / (impl_->scale * substep_s);
}

void checkBox2dRange(const Arena& arena, const Box2dBodyRange& bodies, double substep_s) {
  const double r = bodies.median_radius_m;
  const double side_m = std::max(arena.width_m, arena.height_m);
  const std::string why = "Box2D computes in float, scaled so that the median robot radius (" + formatWith("%.6g", r) +
                          " m) is 0.5 units";
  if (!(side_m <= kMaxBox2dArenaOverRadius * r))
    throw InputError("the arena's larger side (" + formatNumber(side_m) + " m) is " + formatWith("%.3g", side_m / r) +
                     " robot radii; Box2D plants allow at most " + formatWith("%.6g", kMaxBox2dArenaOverRadius) + " (" + why +
                     ", and float positions resolve its 0.005-unit contact slop only within " +
                     formatWith("%.6g", kMaxBox2dArenaOverRadius / 4.0) + " units of the centre): use robots of radius >= " +
                     formatWith("%.3g", side_m / kMaxBox2dArenaOverRadius) + " m, a smaller arena, or the ideal plant");
  if (!(bodies.max_radius_m <= kMaxBox2dRadiusRatio * r) || !(bodies.min_radius_m * kMaxBox2dRadiusRatio >= r))
    throw InputError("robot radii from " + formatNumber(bodies.min_radius_m) + " m to " + formatNumber(bodies.max_radius_m) +
                     " m around a median of " + formatWith("%.6g", r) + " m: Box2D plants allow radii within a factor " +
                     formatNumber(kMaxBox2dRadiusRatio) + " of the median (" + why +
                     "; a smaller disc would sink below its 0.005-unit contact slop, a larger one leave its tuned range)");
  for (const double mass : {bodies.min_mass_kg, bodies.max_mass_kg})
    if (!(mass >= kMinBox2dMass_kg && mass <= kMaxBox2dMass_kg))
      throw InputError("robot mass " + formatNumber(mass) + " kg: Box2D plants allow [" + formatWith("%g", kMinBox2dMass_kg) +
                       ", " + formatWith("%g", kMaxBox2dMass_kg) + "] kg (Box2D holds masses, inverse masses and impulses in "
                       "float: a smaller mass underflows and Box2D takes it for 1 kg, a larger one overflows)");
  if (substep_s != 0.0 && !(substep_s >= kMinBox2dStep_s))
    throw InputError("physics substep dt / substeps = " + formatNumber(substep_s) + " s: Box2D plants allow >= " +
                     formatNumber(kMinBox2dStep_s) + " s (Box2D's step time is a float, and the actuator noise's "
                     "force grows as 1 / sqrt(substep))");
}

void checkBox2dRange(const WorldDescription& description, double substep_s) {
  Box2dBodyRange bodies;
  if (description.robots.empty()) throw ContractError("checkBox2dRange: no robots");
  bodies.median_radius_m = 0.5 / detail::internalScale(description);
  bodies.min_radius_m = bodies.max_radius_m = description.robots.front().radius_m;
  bodies.min_mass_kg = bodies.max_mass_kg = description.robots.front().mass_kg;
  for (const RobotBody& robot : description.robots) {
    bodies.min_radius_m = std::min(bodies.min_radius_m, robot.radius_m);
    bodies.max_radius_m = std::max(bodies.max_radius_m, robot.radius_m);
    bodies.min_mass_kg = std::min(bodies.min_mass_kg, robot.mass_kg);
    bodies.max_mass_kg = std::max(bodies.max_mass_kg, robot.mass_kg);
  }
  checkBox2dRange(description.arena, bodies, substep_s);
}

double noiseSpeedBound(const ActuatorNoise& noise) {
  return World::kNoiseSpeedBoundOverSpread * std::sqrt(noise.sigma_m2_per_s * noise.tracker_gain_per_s);
}

int box2dStepsForNoise(const ActuatorNoise& noise, double box2d_units_per_m, double substep_s) {
  const double travel = noiseSpeedBound(noise) * substep_s * box2d_units_per_m;  // Box2D units per substep
  // In double until bounded: a huge sigma would overflow int (the plants refuse above 1000 steps).
  const double steps = std::ceil(travel / (World::kNoiseShareOfMaxTranslation * b2_maxTranslation));
  return steps >= 1e9 || std::isnan(steps) ? 1000000000 : std::max(1, static_cast<int>(steps));
}

int box2dStepsForNoise(const WorldDescription& description, double substep_s) {
  return box2dStepsForNoise(description.noise, detail::internalScale(description), substep_s);
}

double World::noiseSpeedBound() const { return engine::noiseSpeedBound(impl_->description.noise); }

int World::box2dStepsPerSubstep(double substep_s) const {
  return box2dStepsForNoise(impl_->description.noise, impl_->scale, substep_s);
}

}  // namespace swarm::engine

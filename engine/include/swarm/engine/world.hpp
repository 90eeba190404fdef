// The physical world: disc robots in a walled arena with static obstacles, stepped by Box2D.
// Box2D is an implementation detail: nothing in this header names it, and every value is in
// scenario units. Internally lengths are scaled so a typical robot radius is about 0.5 Box2D units.
#pragma once

#include <swarm/common/rng.hpp>
#include <swarm/common/stop.hpp>
#include <swarm/engine/world_description.hpp>

#include <cstdint>
#include <memory>
#include <vector>

namespace swarm::engine {

struct ContactStats {
  int touching_pairs = 0;            // robot-robot and robot-static contacts that touch
  double max_penetration_m = 0.0;    // largest overlap depth over all touching contacts
};

class World {
 public:
  // Validates the description and the positions (throws InputError), builds the bodies.
  World(const WorldDescription& description, const PointArray& initial_positions_m,
        std::uint64_t noise_seed);
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  int robotCount() const;
  const WorldDescription& description() const;

  // Advances substeps physics steps of substep_s each. forces_N (N x 2) is held constant over
  // them; actuator noise is drawn fresh every substep. Positions and velocities are refreshed
  // afterwards, in bulk; contact stats (of the last step, whenever asked) when contacts() is
  // next called. stop, if given, is asked between the Box2D steps of a substep (small robots take
  // several, box2dStepsPerSubstep); a StopRequested thrown there leaves the world mid-substep, so it
  // is only for a run that ends.
  void step(const PointArray& forces_N, double substep_s, int substeps, const PhaseStopCheck* stop = nullptr);

  const PointArray& positions() const;    // m
  const PointArray& velocities() const;   // m/s
  const ContactStats& contacts() const;

  // Wall time spent inside b2World::Step (steady clock around each call), summed over every
  // substep since construction, in seconds. The physics figures in docs/performance.md are
  // ratios to it.
  double box2dStepSeconds() const;

  // True when the engine's no-op replacement of Box2D's internal profiling timers is in effect
  // (see world.cpp; b2Profile then reads zero, nothing here uses it).
  static bool box2dInternalTimersDisabled();

  // A robot that fails becomes a static obstacle where it stands (force and noise ignored).
  void freezeRobot(int index);
  bool isFrozen(int index) const;

  // Largest speed (m/s) at which one substep of substep_s stays inside Box2D's per-step
  // translation limit, given the internal scale.
  double maxSafeSpeed(double substep_s) const;

  // The actuator noise's speed, which the speed limit does not see: under the PD tracker a free
  // robot's velocity is an Ornstein-Uhlenbeck process of std sqrt(sigma kp) per axis, and |v|
  // exceeds kNoiseSpeedBoundOverSpread times that for about 1e-7 of the draws (Rayleigh, e^-16).
  static constexpr double kNoiseSpeedBoundOverSpread = 5.66;
  double noiseSpeedBound() const;  // m/s
  // step() divides each substep into this many Box2D steps, so that noiseSpeedBound() moves a robot
  // at most kNoiseShareOfMaxTranslation of Box2D's per-step translation limit (the command gets
  // at most half of it, Box2dPlant's speed cap): Box2D's clamp never cuts the noise, and robots of
  // any size diffuse with sigma. 1 for the paper's 5 mm robots and noise.
  static constexpr double kNoiseShareOfMaxTranslation = 0.25;
  int box2dStepsPerSubstep(double substep_s) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// What Box2D simulates faithfully, checked by every Box2D world (World, PartitionedWorld,
// DiffDriveWorld) and, before anything is built, by the Box2D plants' validation. Box2D computes in
// float with tolerances (a linear slop of 0.005 units) tuned for bodies about a unit across, and the
// internal scale puts the median robot radius at 0.5 units, so:
//  - the arena's larger side is at most kMaxBox2dArenaOverRadius median radii: float positions then
//    resolve 0.002 units (0.4 of the slop) everywhere up to the walls;
//  - every radius is within kMaxBox2dRadiusRatio of the median (internal radii 0.025 to 10 units: no
//    disc below 5 slops, none larger than Box2D's tuned range);
//  - every mass is in [kMinBox2dMass_kg, kMaxBox2dMass_kg] (masses, inverse masses and impulses are
//    float; beyond it they underflow to zero, which Box2D replaces by 1 kg, or overflow);
//  - a Box2D step is at least kMinBox2dStep_s (its time is a float; the noise force grows as 1/sqrt(h)).
// Throws InputError naming the value, the allowed range and the reason.
inline constexpr double kMaxBox2dArenaOverRadius = 65536.0;
inline constexpr double kMaxBox2dRadiusRatio = 20.0;
inline constexpr double kMinBox2dMass_kg = 1e-12;
inline constexpr double kMaxBox2dMass_kg = 1e12;
inline constexpr double kMinBox2dStep_s = 1e-9;
struct Box2dBodyRange {
  double min_radius_m = 0.0, median_radius_m = 0.0, max_radius_m = 0.0;
  double min_mass_kg = 0.0, max_mass_kg = 0.0;
};
void checkBox2dRange(const Arena& arena, const Box2dBodyRange& bodies, double substep_s);
// The same for a description's robots (substep_s 0: not checked).
void checkBox2dRange(const WorldDescription& description, double substep_s = 0.0);

// World's and PartitionedWorld's noise figures: the noise's speed bound (m/s) and the Box2D steps a
// substep needs so that it stays within kNoiseShareOfMaxTranslation of the per-step clamp.
double noiseSpeedBound(const ActuatorNoise& noise);
int box2dStepsForNoise(const ActuatorNoise& noise, double box2d_units_per_m, double substep_s);
// The same for a description, at the internal scale World and PartitionedWorld would use.
int box2dStepsForNoise(const WorldDescription& description, double substep_s);

// The paper's own model, for the `ideal` physics mode: point robots,
// X += v dt + sqrt(2 sigma dt) N(0, I), reflecting walls. Obstacles are ignored.
// N < kParallelMinRobots: one noise stream (Rng(noise_seed), polar normals) in robot order, as
// always. N >= kParallelMinRobots: chunks of kParallelRobotsPerChunk robots stepped in parallel
// on swarm::defaultThreadPool(), chunk c with its own stream Rng(Rng::streamSeed(noise_seed, c))
// and ziggurat normals; identical for any thread count.
class PointWorld {
 public:
  static constexpr int kParallelMinRobots = 65536;
  static constexpr int kParallelRobotsPerChunk = 16384;

  PointWorld(const Arena& arena, const PointArray& initial_positions_m, double sigma_m2_per_s,
             std::uint64_t noise_seed);

  int robotCount() const { return static_cast<int>(positions_.rows()); }
  void step(const PointArray& velocities_m_per_s, double dt_s);
  const PointArray& positions() const { return positions_; }

  // The same step on positions the caller owns (N x 2; a simulation's state), advanced in place
  // instead of copied out (16 MB a period at 1M robots). Point robots move with the commanded
  // velocity (frozen robots: not at all), so the caller needs no velocity output.
  // Shares the noise streams and frozen flags with step(v, dt): use one form per PointWorld.
  void step(const PointArray& velocities_m_per_s, double dt_s, PointArray& positions_m);
  // The same, also writing each robot's velocity of the step (the command; 0 when frozen) into
  // velocities_out_m_per_s (N x 2) in the same pass.
  void step(const PointArray& velocities_m_per_s, double dt_s, PointArray& positions_m,
            PointArray& velocities_out_m_per_s);
  // The commanded velocity of the last step (point robots have no inertia).
  const PointArray& velocities() const { return velocities_; }

  // A failed robot stops where it stands: velocity 0, no noise (as World::freezeRobot).
  void freezeRobot(int index);
  bool isFrozen(int index) const;

 private:
  void stepInPlace(const PointArray& velocities_m_per_s, double dt_s, PointArray& positions_m,
                   PointArray* velocities_out);
  void stepParallel(const PointArray& velocities_m_per_s, double dt_s, double noise_m, PointArray& positions_m,
                    PointArray* velocities_out);

  Arena arena_;
  double sigma_m2_per_s_;
  Rng rng_;
  std::vector<Rng> streams_;  // per chunk, large N only
  PointArray positions_;
  PointArray velocities_;
  std::vector<unsigned char> frozen_;  // per robot; empty until the first freeze
};

}  // namespace swarm::engine

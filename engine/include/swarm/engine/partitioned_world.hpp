// The physical world of engine::World split into K strips, each its own Box2D world stepped on its
// own pool thread (docs/engine.md, "Partitioned world"). Same units, same internal scale, same
// bodies, walls and obstacles as World; nothing here names a Box2D type.
//
// Coupling across a cut: every robot within the ghost margin of a foreign strip has a ghost there,
// a copy teleported at the start of each substep to the owner's exact state (position, angle,
// velocities). In the default mode the ghosts within one diameter of the strip (those that can touch
// its robots) are the robot itself, with its mass, force and noise, in the neighbour's contact solve;
// deeper ones are a heavy backing without force (the crowd behind them). Ghost results are thrown
// away, only the owner's count. A robot that crosses a cut changes owner at the start of the next
// substep: its ghost body in the new strip becomes the real one (contacts and warm starting kept),
// the old body becomes the ghost. Actuator noise is drawn per robot and substep from (seed, robot,
// substep), so it does not depend on which strip holds a robot, and a run is bitwise the same for
// any thread count (the strips are the pool's chunks).
#pragma once

#include <swarm/engine/world.hpp>
#include <swarm/engine/world_description.hpp>

#include <cstdint>
#include <memory>
#include <vector>

namespace swarm::engine {

enum class GhostMode {
  Dynamic,    // dynamic bodies: the robot itself near the strip, a heavy backing deeper (a pair across a cut is solved as one)
  Kinematic,  // ghosts move with the owner's velocity and are not pushed (each side bounces off an immovable copy)
};

struct PartitionOptions {
  int regions = 2;                       // K strips (1 allowed: one world, no ghosts)
  GhostMode ghosts = GhostMode::Dynamic;
  // Ghost margin in robot diameters (largest robot): every robot within it of a strip has a ghost
  // there. Dynamic mode: the ghosts within dynamic_depth (those that can touch the strip's robots)
  // are the robot itself, the deeper ones a heavy backing without force (the crowd behind them).
  double margin_diameters = 2.0;
  double dynamic_depth_diameters = 1.0;
  // Rebalance the cuts (robot count quantiles) when the largest strip holds more than
  // (1 + threshold) N / K robots.
  double rebalance_threshold = 0.05;
};

// What the partition did, since construction.
struct PartitionStats {
  int regions = 1;
  int axis = 0;                     // 0: cuts at constant x (strips side by side), 1: constant y
  GhostMode ghosts = GhostMode::Dynamic;
  double ghost_margin_m = 0.0;
  double min_strip_m = 0.0;         // no strip is narrower (at least twice the margin)
  std::vector<double> cuts_m;       // the K - 1 interior cuts along the axis, ascending
  std::int64_t substeps = 0;
  std::int64_t migrations = 0;      // robots that changed strip by crossing a cut
  std::int64_t rebalances = 0;
  std::int64_t rebalance_moves = 0; // robots that changed strip because a rebalance moved the cuts
  std::int64_t ghost_substeps = 0;  // ghost bodies summed over substeps
  std::int64_t ghosts_created = 0;
  double parallel_wall_s = 0.0;     // wall time of the parallel phase (= box2dStepSeconds())
  double serial_s = 0.0;            // rebalancing between substeps
  std::vector<double> region_step_s;      // per strip: time inside its b2World::Step
  std::vector<double> region_exchange_s;  // per strip: migration, ghosts, forces, noise, copy-out
  // Thread CPU time (immune to other processes taking the cores): per strip, its whole substeps;
  // and summed over substeps, the slowest strip's: the parallel phase on idle cores, less the fork-join.
  std::vector<double> region_cpu_s;
  std::vector<double> region_step_cpu_s;  // of which inside b2World::Step
  double critical_cpu_s = 0.0;
};

class PartitionedWorld {
 public:
  static constexpr int kMaxRegions = 64;

  // Validates the description and the positions (InputError), and that K strips at least
  // minStripWidth() wide fit across the arena. The first cuts balance the initial positions.
  PartitionedWorld(const WorldDescription& description, const PointArray& initial_positions_m,
                   std::uint64_t noise_seed, PartitionOptions options);
  ~PartitionedWorld();
  PartitionedWorld(const PartitionedWorld&) = delete;
  PartitionedWorld& operator=(const PartitionedWorld&) = delete;

  int robotCount() const;
  int regionCount() const;
  const WorldDescription& description() const;

  // As World::step: forces_N (N x 2) held over the substeps, fresh noise each substep; per
  // substep, one parallel run over the strips (exchange, forces, b2World::Step, copy-out).
  void step(const PointArray& forces_N, double substep_s, int substeps);

  const PointArray& positions() const;    // m, robot order
  const PointArray& velocities() const;   // m/s
  // Touching pairs counted once (a pair across a cut by the strip that owns the lower id, its
  // overlap from the owners' positions); ghosts' own contacts are not counted.
  const ContactStats& contacts() const;

  // Wall time of the parallel phase of every substep (all strips' exchange, noise, Step and
  // copy-out, which run together), in seconds: what the strips cost the caller.
  double box2dStepSeconds() const;
  const PartitionStats& stats() const;

  void freezeRobot(int index);
  bool isFrozen(int index) const;
  double maxSafeSpeed(double substep_s) const;
  double noiseSpeedBound() const;  // as World's
  // As World's; the strips take one Box2D step a substep, so the plant refuses a noise that needs more.
  int box2dStepsPerSubstep(double substep_s) const;

  int regionOf(int robot) const;  // the strip that owns it now
  int ghostCount() const;         // ghost bodies in all strips now

  // The ghost margin (m) and the narrowest strip allowed, for a description and options.
  static double ghostMargin_m(const WorldDescription& description, const PartitionOptions& options);
  static double minStripWidth_m(const WorldDescription& description, const PartitionOptions& options);
  // The most strips that fit across the arena's longer side (>= 1, <= kMaxRegions).
  static int maxRegions(const WorldDescription& description, const PartitionOptions& options);
  // `auto` (the plant's default): one strip per kAutoRobotsPerRegion robots (so one world below
  // twice that), each at least kAutoStripMargins ghost margins wide (narrower strips carry too many
  // ghosts), at most maxRegions. It depends on the swarm and the arena only, never on the machine:
  // the same command gives the same run everywhere; the pool's threads only schedule the strips (K
  // may exceed them: smaller worlds are cheaper per body). Measured: docs/performance.md.
  static constexpr int kAutoRobotsPerRegion = 2500;
  static constexpr double kAutoStripMargins = 25.0;
  static int autoRegions(const WorldDescription& description);

  // Actuator noise of robot `robot` at global substep `substep`: two standard normals (x, y), the
  // polar method on Rng(streamSeed(streamSeed(seed, robot), substep)). A pure function, so owner
  // and ghosts draw the same numbers.
  static void noiseNormals(std::uint64_t noise_seed, int robot, std::int64_t substep, double& nx, double& ny);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace swarm::engine

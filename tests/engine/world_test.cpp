#include "engine_test_support.hpp"

#include <swarm/common/hash.hpp>
#include <swarm/engine/world.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

namespace swarm::engine {
namespace {

using testing::sameRobots;
using testing::TrackedWorld;
using testing::velocitiesToward;

// ---------------------------------------------------------------------------------------------
// Free diffusion: a robot held at v_ref = 0 by its tracker, pushed by the actuator noise, must
// diffuse with MSD = 4 sigma t (the definition of sigma, not the engine's formula).

double measureDiffusionRatio(double sigma_m2_per_s, control::PdGains gains) {
  const Arena arena{2.0, 2.0};
  WorldDescription d = sameRobots(1000, 0.002, 0.02, arena);
  d.noise.sigma_m2_per_s = sigma_m2_per_s;
  d.noise.tracker_gain_per_s = gains.kp_per_s;
  // Sparse (area fraction 0.003) and 0.3 m clear of the walls: collisions and walls are rare.
  Rng rng(11);
  const PointArray start = sampleRobotPositions(
      d, [](const Vec2& p) { return (p.array() > 0.3).all() && (p.array() < 1.7).all() ? 1.0 : 0.0; },
      rng);
  TrackedWorld tracked(d, start, 5, gains);
  const double h_s = 0.002;
  const PointArray hold = PointArray::Zero(1000, 2);
  for (int k = 0; k < 500; ++k) tracked.substep(hold, h_s);  // 1 s: velocities reach steady state
  const PointArray origin = tracked.world.positions();
  const int measured_substeps = 2000;  // 4 s = 80 tracker time constants (bias ~ 1/(kp t) ~ 1%)
  for (int k = 0; k < measured_substeps; ++k) tracked.substep(hold, h_s);
  const double msd_m2 = (tracked.world.positions() - origin).rowwise().squaredNorm().mean();
  return msd_m2 / (4.0 * sigma_m2_per_s * measured_substeps * h_s);
}

TEST(WorldDiffusion, FreeRobotsHeldAtRestDiffuseWithSigma) {
  const double ratio_p = measureDiffusionRatio(1e-4, {20.0, 0.0});
  const double ratio_pd = measureDiffusionRatio(2.5e-5, {20.0, 0.3});  // kd telescopes out
  std::printf("MSD/(4 sigma t): sigma 1e-4 kd 0 -> %.4f, sigma 2.5e-5 kd 0.3 -> %.4f\n", ratio_p,
              ratio_pd);
  EXPECT_NEAR(ratio_p, 1.0, 0.1);
  EXPECT_NEAR(ratio_pd, 1.0, 0.1);
}

// Issue 17: the noise's velocity spread (sqrt(sigma kp) per axis) must not meet Box2D's per-step
// translation clamp, whatever the robots' size: small robots have a fine internal scale, so a
// substep is split into enough Box2D steps. Before, r = 0.3 mm robots diffused at 0.18 sigma.
double measureFreeDiffusion(double radius_m, double sigma_m2_per_s, double substep_s, int* box2d_steps) {
  constexpr int kRobots = 400;
  // Sparse at every size (area fraction ~0.005 in the inner 60%, spacing >> the 0.15 m each robot
  // diffuses): collisions would slow diffusion, and with side = 120 r they cut r = 5 cm to 0.76.
  const double side_m = std::max(2.0, 1000.0 * radius_m);
  WorldDescription d = sameRobots(kRobots, radius_m, 0.01, {side_m, side_m});
  d.noise.sigma_m2_per_s = sigma_m2_per_s;
  const double margin = 0.2 * side_m;
  Rng rng(5);
  const PointArray start = sampleRobotPositions(
      d, [&](const Vec2& p) { return (p.array() > margin).all() && (p.array() < side_m - margin).all() ? 1.0 : 0.0; },
      rng);
  TrackedWorld tracked(d, start, 9, {20.0, 0.0});
  *box2d_steps = tracked.world.box2dStepsPerSubstep(substep_s);
  const PointArray hold = PointArray::Zero(kRobots, 2);
  for (int k = 0; k < static_cast<int>(0.5 / substep_s); ++k) tracked.substep(hold, substep_s);  // steady state
  const PointArray origin = tracked.world.positions();
  const int measured = static_cast<int>(3.0 / substep_s);  // 60 tracker time constants
  for (int k = 0; k < measured; ++k) tracked.substep(hold, substep_s);
  const double msd_m2 = (tracked.world.positions() - origin).rowwise().squaredNorm().mean();
  return msd_m2 / (4.0 * sigma_m2_per_s * measured * substep_s);
}

TEST(WorldDiffusion, FreeRobotsOfEverySizeDiffuseWithSigma) {
  for (const double radius_m : {0.0003, 0.001, 0.005, 0.05, 0.5}) {
    int steps = 0;
    const double ratio = measureFreeDiffusion(radius_m, 0.002, 0.005, &steps);
    std::printf("r = %g m: MSD/(4 sigma t) = %.3f with %d Box2D steps per substep\n", radius_m, ratio, steps);
    EXPECT_NEAR(ratio, 1.0, 0.15) << "radius " << radius_m;
  }
}

TEST(WorldDiffusion, ThePapersRobotsKeepOneBox2dStepPerSubstep) {
  WorldDescription d = sameRobots(2, 0.005, 0.01);
  d.noise.sigma_m2_per_s = 0.0005;  // the paper's sigma and 5 mm robots: the pinned runs are unchanged
  PointArray start(2, 2);
  start << 0.3, 0.3, 0.7, 0.7;
  const World world(d, start, 1);
  EXPECT_EQ(world.box2dStepsPerSubstep(0.005), 1);
  d.robots.assign(2, RobotBody{0.0003, 0.01, 0.3, 0.1});
  d.noise.sigma_m2_per_s = 0.002;
  EXPECT_GT(World(d, start, 1).box2dStepsPerSubstep(0.005), 8);
}

TEST(WorldDiffusion, NoNoiseMeansNoMotion) {
  const WorldDescription d = sameRobots(2, 0.005, 0.01);
  PointArray start(2, 2);
  start << 0.3, 0.3, 0.7, 0.7;
  World world(d, start, 1);
  world.step(PointArray::Zero(2, 2), 0.001, 100);
  EXPECT_LT((world.positions() - start).cwiseAbs().maxCoeff(), 1e-7);
  EXPECT_EQ(world.velocities().cwiseAbs().maxCoeff(), 0.0);
}

// ---------------------------------------------------------------------------------------------
// Tracking: one free robot, velocity step. References are the discrete recursions of the tracker
// under semi-implicit Euler, written out here.

struct StepResponse {
  std::vector<double> v_m_per_s;  // after each substep
};

StepResponse runStep(control::PdGains gains, double target_m_per_s, double max_accel, int steps,
                     double h_s) {
  WorldDescription d = sameRobots(1, 0.005, 0.037);  // mass not from any density
  PointArray start(1, 2);
  start << 0.2, 0.5;
  TrackedWorld tracked(d, start, 1, gains, max_accel);
  PointArray v_ref(1, 2);
  v_ref << target_m_per_s, 0.0;
  StepResponse response;
  for (int k = 0; k < steps; ++k) {
    tracked.substep(v_ref, h_s);
    response.v_m_per_s.push_back(tracked.world.velocities()(0, 0));
    EXPECT_NEAR(tracked.world.velocities()(0, 1), 0.0, 1e-9);
  }
  return response;
}

int firstIndexReaching(const std::vector<double>& v, double level) {
  for (std::size_t k = 0; k < v.size(); ++k)
    if (v[k] >= level) return static_cast<int>(k) + 1;  // substeps taken
  return -1;
}

TEST(WorldTracking, ProportionalStepReachesNinetyPercentInLn10OverKp) {
  const double kp = 20.0, h = 0.001, target = 0.2;
  const StepResponse r = runStep({kp, 0.0}, target, std::numeric_limits<double>::infinity(), 300, h);
  // e[k] = (1 - kp h)^k e[0]: 90% after ceil(ln 0.1 / ln(1 - kp h)) substeps (~ ln(10)/kp s).
  const int k90 = static_cast<int>(std::ceil(std::log(0.1) / std::log(1.0 - kp * h)));
  EXPECT_NEAR(k90 * h, std::log(10.0) / kp, 2 * h);
  EXPECT_NEAR(firstIndexReaching(r.v_m_per_s, 0.9 * target), k90, 1);
  // First order: no overshoot (float slack only).
  EXPECT_LE(*std::max_element(r.v_m_per_s.begin(), r.v_m_per_s.end()), target * (1 + 1e-5));
  EXPECT_NEAR(r.v_m_per_s.back(), target, 5e-3 * target);  // 0.98^300 = 0.2% left
}

TEST(WorldTracking, PdStepOvershootWithinTheGainsBound) {
  const double kp = 20.0, kd = 0.5, h = 0.001, target = 0.2;
  const int steps = 400;
  const StepResponse r = runStep({kp, kd}, target, std::numeric_limits<double>::infinity(), steps, h);
  // Error recursion: first substep has no derivative term, then
  // e[k+1] = (1 - kp h - kd) e[k] + kd e[k-1].
  std::vector<double> e{target, (1.0 - kp * h) * target};
  while (static_cast<int>(e.size()) <= steps)
    e.push_back((1.0 - kp * h - kd) * e.back() + kd * e[e.size() - 2]);
  double bound_overshoot = 0.0, measured_overshoot = 0.0;
  std::vector<double> reference;
  for (int k = 1; k <= steps; ++k) {
    reference.push_back(target - e[k]);
    bound_overshoot = std::max(bound_overshoot, -e[k] / target);
    measured_overshoot = std::max(measured_overshoot, r.v_m_per_s[k - 1] / target - 1.0);
    EXPECT_NEAR(r.v_m_per_s[k - 1], target - e[k], 1e-4 * target) << "substep " << k;
  }
  EXPECT_LE(measured_overshoot, bound_overshoot + 1e-4);
  EXPECT_NEAR(firstIndexReaching(r.v_m_per_s, 0.9 * target),
              firstIndexReaching(reference, 0.9 * target), 1);
}

TEST(WorldTracking, SaturatedForceLimitsAcceleration) {
  const double kp = 20.0, h = 0.001, target = 0.2;
  const double max_accel = 0.25 * kp * target;  // binds for the first ~3/4 of the error
  const StepResponse r = runStep({kp, 0.0}, target, max_accel, 400, h);
  double previous = 0.0, largest = 0.0;
  for (double v : r.v_m_per_s) {
    largest = std::max(largest, (v - previous) / h);
    previous = v;
  }
  EXPECT_LE(largest, max_accel * (1 + 1e-4));
  EXPECT_GE(largest, max_accel * (1 - 1e-4));  // the limit was actually reached
  EXPECT_NEAR(r.v_m_per_s.back(), target, 5e-3 * target);
}

// ---------------------------------------------------------------------------------------------
// Containment: fast robots driven at the walls, the obstacles and each other never get out.

WorldDescription obstacleCourse(int robots, double radius_m) {
  WorldDescription d = sameRobots(robots, radius_m, 0.01);
  d.obstacles.push_back(CircleObstacle{{0.3, 0.7}, 0.08});
  d.obstacles.push_back(BoxObstacle{{0.7, 0.3}, {0.1, 0.03}, 0.6});
  d.obstacles.push_back(PolygonObstacle{{{0.62, 0.62}, {0.8, 0.6}, {0.85, 0.75}, {0.7, 0.85}}});
  return d;
}

TEST(WorldContainment, NothingLeavesTheArenaOrEntersAnObstacle) {
  const int n = 1000;
  const double r = 0.005, h = 0.001;
  const double speed = 0.2 * r / h;  // 1 m/s: 0.2 radii per substep, 5% of maxSafeSpeed
  const WorldDescription d = obstacleCourse(n, r);
  Rng rng(3);
  TrackedWorld tracked(d, sampleRobotPositions(d, {}, rng), 9, {20.0, 0.0}, 200.0);
  ASSERT_LT(speed, 0.2 * tracked.world.maxSafeSpeed(h));
  // Tolerance: 4% of the radius, i.e. 4 Box2D slops (b2_linearSlop = 0.005 units = 1% of r).
  // Box2D's continuous collision stops a disc hitting a static shape at a target separation of
  // -3 slops (tolerance 0.25 slop), and the position solver only corrects overlap beyond 1 slop.
  // Walls and polygons have a 2-slop skin, so against them the true overlap is smaller.
  const double tol = 0.04 * r;
  // Phases of 250 substeps (0.25 m of travel): all toward the centre (head-on crowding), then each
  // robot along its own random heading (into the walls, the obstacles and each other).
  PointArray v_ref(n, 2);
  double worst_wall = 0.0;
  int obstacle_entries = 0;
  for (int k = 0; k < 10000; ++k) {
    const int phase = k / 250;
    if (phase % 2 == 0) {
      velocitiesToward(tracked.world.positions(), {0.5, 0.5}, speed, 1e-9, v_ref);
    } else if (k % 250 == 0) {
      for (int i = 0; i < n; ++i) {
        const double angle = rng.uniform(0.0, 2.0 * std::numbers::pi);
        v_ref.row(i) << speed * std::cos(angle), speed * std::sin(angle);
      }
    }
    tracked.substep(v_ref, h);
    const PointArray& p = tracked.world.positions();
    for (int i = 0; i < n; ++i) {
      const double x = p(i, 0), y = p(i, 1);
      worst_wall = std::max({worst_wall, r - x, x - (1.0 - r), r - y, y - (1.0 - r)});
      for (std::size_t o = 0; o < d.obstacles.size(); ++o)
        if (isInsideObstacle(d.obstacles[o], p.row(i).transpose(), r - tol)) {
          if (obstacle_entries++ == 0)
            std::printf("robot %d entered obstacle %zu at substep %d\n", i, o, k);
        }
    }
  }
  std::printf("containment: worst wall overlap %.4f r\n", worst_wall / r);
  EXPECT_LT(worst_wall, tol);
  EXPECT_EQ(obstacle_entries, 0);
}

// ---------------------------------------------------------------------------------------------
// Collisions.

TEST(WorldCollisions, SettledCrowdPenetratesLessThanFivePercentOfRadius) {
  const int n = 300;
  const double r = 0.005, h = 0.002;
  const WorldDescription d = sameRobots(n, r, 0.01);
  Rng rng(4);
  TrackedWorld tracked(d, sampleRobotPositions(d, {}, rng), 2, {20.0, 0.0}, 10.0);
  PointArray v_ref(n, 2);
  for (int k = 0; k < 2500; ++k) {  // 5 s toward the centre at up to 0.2 m/s: a packed crowd
    velocitiesToward(tracked.world.positions(), {0.5, 0.5}, 0.2, 0.01, v_ref);
    tracked.substep(v_ref, h);
  }
  const double crowd_radius = std::sqrt(n * r * r / 0.9069);  // hexagonal packing
  const double mean_distance =
      (tracked.world.positions().rowwise() - Vec2(0.5, 0.5).transpose()).rowwise().norm().mean();
  EXPECT_LT(mean_distance, 1.2 * 2.0 / 3.0 * crowd_radius);  // packed disc: 2/3 of its radius
  const double pressed_penetration = tracked.world.contacts().max_penetration_m;
  v_ref.setZero();
  for (int k = 0; k < 500; ++k) tracked.substep(v_ref, h);
  const ContactStats& c = tracked.world.contacts();
  std::printf("crowd: mean distance %.4f m (packed disc %.4f), pressed max penetration %.4f r, "
              "settled: %d touching, max penetration %.4f r\n",
              mean_distance, 2.0 / 3.0 * crowd_radius, pressed_penetration / r, c.touching_pairs,
              c.max_penetration_m / r);
  EXPECT_GT(c.touching_pairs, n / 2);  // still a crowd in contact, not scattered
  EXPECT_LT(c.max_penetration_m, 0.05 * r);
  EXPECT_GE(c.max_penetration_m, 0.0);
}

TEST(WorldCollisions, DrivenRobotPushesRestingRobot) {
  const WorldDescription d = sameRobots(2, 0.005, 0.01);
  PointArray start(2, 2);
  start << 0.3, 0.5, 0.4, 0.5;
  TrackedWorld tracked(d, start, 1, {20.0, 0.0});
  World& world = tracked.world;
  PointArray forces = PointArray::Zero(2, 2);
  bool touched = false;
  for (int k = 0; k < 1000; ++k) {  // push robot 0 with a constant 0.01 N along +x; 1 is passive
    forces(0, 0) = 0.01;
    world.step(forces, 0.001, 1);
    touched = touched || world.contacts().touching_pairs > 0;
  }
  EXPECT_TRUE(touched);
  EXPECT_GT(world.positions()(1, 0), 0.4 + 0.05);  // pushed well over its own size
  EXPECT_NEAR(world.positions()(1, 1), 0.5, 1e-3);
  EXPECT_GT(world.velocities()(1, 0), 0.0);
  EXPECT_GT(world.positions()(1, 0) - world.positions()(0, 0), 2 * 0.005 * 0.95);  // no pass-through
}

// ---------------------------------------------------------------------------------------------
// Scale: 5 mm robots in a 1 m arena and 0.5 m robots in a 100 m arena, with speeds, forces and
// sigma scaled to match, trace the same trajectories in units of the radius.

PointArray runScaled(double length_scale, const PointArray& unit_start, int substeps) {
  const double r = 0.005 * length_scale;
  WorldDescription d = sameRobots(static_cast<int>(unit_start.rows()), r, 0.01,
                                  {1.0 * length_scale, 1.0 * length_scale});
  for (std::size_t i = 0; i < d.robots.size(); i += 3) d.robots[i].radius_m = 1.6 * r;
  d.noise.sigma_m2_per_s = 1e-5 * length_scale * length_scale;
  TrackedWorld tracked(d, unit_start * length_scale, 21, {20.0, 0.0}, 5.0 * length_scale);
  PointArray v_ref(unit_start.rows(), 2);
  const Vec2 centre(0.5 * length_scale, 0.5 * length_scale);
  for (int k = 0; k < substeps; ++k) {
    velocitiesToward(tracked.world.positions(), centre, 0.2 * length_scale, 0.05 * length_scale,
                     v_ref);
    tracked.substep(v_ref, 0.002);
  }
  return tracked.world.positions() / length_scale;
}

TEST(WorldScale, TinyAndLargeRobotsTraceTheSameScaledTrajectories) {
  WorldDescription d = sameRobots(100, 0.005, 0.01);
  for (std::size_t i = 0; i < d.robots.size(); i += 3) d.robots[i].radius_m = 0.008;
  Rng rng(8);
  const PointArray start = sampleRobotPositions(d, {}, rng);
  const PointArray small = runScaled(1.0, start, 1500);
  const PointArray large = runScaled(100.0, start, 1500);
  const double moved = (small - start).rowwise().norm().mean();
  EXPECT_GT(moved, 0.1);  // they travelled and collided, not a trivial comparison
  const double worst = (small - large).cwiseAbs().maxCoeff();
  std::printf("scale: mean travel %.3f m, largest scaled difference %.3g radii\n", moved,
              worst / 0.005);
  EXPECT_LT(worst, 1e-6 * 0.005);
}

// ---------------------------------------------------------------------------------------------
// Determinism.

std::uint64_t runSeeded(std::uint64_t noise_seed) {
  WorldDescription d = sameRobots(200, 0.005, 0.01);
  d.noise.sigma_m2_per_s = 1e-4;
  Rng rng(99);
  TrackedWorld tracked(d, sampleRobotPositions(d, {}, rng), noise_seed, {20.0, 0.0}, 5.0);
  PointArray v_ref(200, 2);
  for (int k = 0; k < 1000; ++k) {
    velocitiesToward(tracked.world.positions(), {0.5, 0.5}, 0.2, 0.05, v_ref);
    tracked.substep(v_ref, 0.001);
  }
  return hashArray(tracked.world.positions());
}

// Issue 25 case 26: a substep of small robots is several Box2D steps, each seconds long at 10^5
// bodies; a stop is answered after the one under way, not at the substep's end.
TEST(WorldStop, AStopIsAnsweredBetweenTheBox2dStepsOfASubstep) {
  WorldDescription d = sameRobots(2, 0.0003, 0.01);
  d.robots.assign(2, RobotBody{0.0003, 0.01, 0.3, 0.1});
  d.noise.sigma_m2_per_s = 0.002;
  PointArray start(2, 2);
  start << 0.3, 0.3, 0.7, 0.7;
  const double substep_s = 0.005;
  World stopped(d, start, 7), reference(d, start, 7);
  const int parts = stopped.box2dStepsPerSubstep(substep_s);
  ASSERT_GT(parts, 2);
  const double box2d_step_s = substep_s / parts;
  ASSERT_EQ(reference.box2dStepsPerSubstep(box2d_step_s), 1);
  const PointArray forces = PointArray::Zero(2, 2);

  stopRequest().store(2);
  const PhaseStopCheck stop("the test's substep", 0.0);
  EXPECT_THROW(stopped.step(forces, substep_s, 1, &stop), StopRequested);
  stopRequest().store(0);
  stopped.step(forces, substep_s, 0);  // no step: refreshes the positions from Box2D
  reference.step(forces, box2d_step_s, 1);  // exactly one Box2D step, the same noise draws
  EXPECT_EQ(hashArray(stopped.positions()), hashArray(reference.positions()));
  EXPECT_NE(hashArray(stopped.positions()), hashArray(PointArray(start)));

  World unstopped(d, start, 7);
  unstopped.step(forces, substep_s, 1, &stop);  // no stop requested: the whole substep
  reference.step(forces, box2d_step_s, parts - 1);
  EXPECT_EQ(hashArray(unstopped.positions()), hashArray(reference.positions()));
}

TEST(WorldDeterminism, SameSeedSamePositionsBitForBit) {
  const std::uint64_t a = runSeeded(42);
  EXPECT_EQ(a, runSeeded(42));
  EXPECT_NE(a, runSeeded(43));
  EXPECT_EQ(a, 0xd90c5e7e1e0dc0b0ull) << std::hex << "hash 0x" << a;  // pinned: Debian's Box2D 2.4.1, x86-64
}

// ---------------------------------------------------------------------------------------------
// Freezing, units, API contracts.

TEST(WorldFreeze, FrozenRobotIgnoresForceAndNoiseAndBlocksOthers) {
  WorldDescription d = sameRobots(2, 0.005, 0.01);
  d.noise.sigma_m2_per_s = 1e-3;
  PointArray start(2, 2);
  start << 0.5, 0.5, 0.45, 0.5;
  World world(d, start, 3);
  world.freezeRobot(0);
  world.freezeRobot(0);  // idempotent
  EXPECT_TRUE(world.isFrozen(0));
  EXPECT_FALSE(world.isFrozen(1));
  PointArray forces = PointArray::Zero(2, 2);
  forces(0, 1) = 1.0;    // ignored
  forces(1, 0) = 0.005;  // drives robot 1 into robot 0
  const Vec2 frozen_at = world.positions().row(0).transpose();
  // Robot 1 is pushed into robot 0 while diffusing (6 cm in 1 s, so it may also slide round it):
  // it must touch robot 0 and never pass through it.
  double closest = 1.0;
  for (int k = 0; k < 500; ++k) {
    world.step(forces, 0.001, 2);
    closest = std::min(closest, (world.positions().row(1) - world.positions().row(0)).norm());
  }
  EXPECT_EQ(Vec2(world.positions().row(0).transpose()), frozen_at);
  EXPECT_EQ(world.velocities().row(0).squaredNorm(), 0.0);
  EXPECT_GT(closest, 2 * 0.005 * 0.95);  // blocked: at most 5% overlap
  EXPECT_LT(closest, 2 * 0.005 * 1.05);  // and it did reach the frozen robot
  EXPECT_THROW(world.freezeRobot(2), ContractError);
}

TEST(WorldUnits, MaxSafeSpeedFollowsTheInternalScale) {
  const WorldDescription d = sameRobots(3, 0.005, 0.01);
  PointArray start(3, 2);
  start << 0.2, 0.2, 0.5, 0.5, 0.8, 0.8;
  const World world(d, start, 1);
  // Median radius 5 mm -> 100 Box2D units per metre; Box2D moves at most 2 units per step.
  EXPECT_DOUBLE_EQ(world.maxSafeSpeed(0.001), 2.0 / (100.0 * 0.001));
  EXPECT_EQ(world.robotCount(), 3);
  EXPECT_EQ(world.description().robots.size(), 3u);
}

// The engine replaces Box2D's per-island profiling timers (world.cpp) and times each
// b2World::Step itself: the replacement must be in effect with Debian's shared libbox2d, and the
// engine's own step time must still be real and grow with the work done.
TEST(WorldProfile, Box2dTimersAreReplacedAndStepTimeIsMeasured) {
  EXPECT_TRUE(World::box2dInternalTimersDisabled());
  const WorldDescription d = sameRobots(200, 0.005, 0.01);
  Rng rng(5);
  World world(d, sampleRobotPositions(d, {}, rng), 1);
  EXPECT_EQ(world.box2dStepSeconds(), 0.0);
  const PointArray forces = PointArray::Zero(200, 2);
  world.step(forces, 0.001, 10);
  const double after_10 = world.box2dStepSeconds();
  EXPECT_GT(after_10, 0.0);
  world.step(forces, 0.001, 100);
  EXPECT_GT(world.box2dStepSeconds(), after_10);
}

TEST(WorldUnits, ConstantForceGivesFOverMAcceleration) {
  const WorldDescription d = sameRobots(1, 0.004, 0.05);
  PointArray start(1, 2);
  start << 0.2, 0.5;
  World world(d, start, 1);
  PointArray force(1, 2);
  force << 0.01, 0.0;  // a = 0.2 m/s^2
  world.step(force, 0.001, 500);
  // Semi-implicit Euler: v = a t exactly, x = a h^2 k (k + 1) / 2.
  EXPECT_NEAR(world.velocities()(0, 0), 0.2 * 0.5, 1e-6);
  EXPECT_NEAR(world.positions()(0, 0) - 0.2, 0.2 * 1e-6 * 500 * 501 / 2, 1e-6);
}

// Calls that break the contract are bugs (ContractError); bad positions are bad input (InputError).
TEST(WorldContracts, BrokenCallsThrowContractErrorBadPositionsInputError) {
  const WorldDescription d = sameRobots(2, 0.005, 0.01);
  PointArray start(2, 2);
  start << 0.3, 0.3, 0.7, 0.7;
  World world(d, start, 1);
  EXPECT_THROW(world.step(PointArray::Zero(3, 2), 0.001, 1), ContractError);
  EXPECT_THROW(world.step(PointArray::Zero(2, 2), 0.0, 1), ContractError);
  EXPECT_THROW(world.step(PointArray::Zero(2, 2), 0.001, -1), ContractError);
  PointArray overlapping(2, 2);
  overlapping << 0.3, 0.3, 0.305, 0.3;
  EXPECT_THROW(World(d, overlapping, 1), InputError);
}

// Issue 25: what Box2D cannot simulate is refused with the reason before a body exists. A radius of
// 1e-40 m, an arena of 1e308 m or 1e39 m scaled to Box2D's units overflowed its float positions and
// tripped its asserts (SIGABRT); a mass of 1e-300 kg became 0 in float, which Box2D takes for 1 kg
// (the robots froze under the tracker's forces), 1e-40 and 1e300 kg made its velocities non-finite.
TEST(WorldContracts, ValuesOutsideBox2dsRangeAreRefusedWithTheReason) {
  PointArray one(1, 2);
  one << 0.5, 0.5;
  const auto refused = [&](const WorldDescription& d, const std::string& part) {
    try {
      World world(d, one, 1);
      return std::string("built");
    } catch (const InputError& e) {
      const std::string what = e.what();
      return what.find(part) != std::string::npos && what.find("float") != std::string::npos ? std::string("") : what;
    }
  };
  EXPECT_EQ(refused(sameRobots(1, 1e-40, 0.01), "robot radii"), "");
  EXPECT_EQ(refused(sameRobots(1, 1e-5, 0.01), "robot radii"), "");  // 1e5 radii across: beyond 65536
  for (const double mass : {1e-300, 1e-40, 1e300}) EXPECT_EQ(refused(sameRobots(1, 0.005, mass), "robot mass"), "");
  WorldDescription wide = sameRobots(1, 0.005, 0.01, Arena{1e8, 1.0});
  one << 5e7, 0.5;
  EXPECT_EQ(refused(wide, "robot radii"), "");
  one << 0.5, 0.5;
  WorldDescription mixed = sameRobots(3, 0.005, 0.01);
  mixed.robots[0].radius_m = 0.0002;  // 25 times smaller than the median
  EXPECT_THROW(checkBox2dRange(mixed), InputError);
  EXPECT_THROW(checkBox2dRange(sameRobots(1, 0.005, 0.01), 1e-12), InputError);  // a float step of 1 ps
  // The edges of the range are allowed: the check is not stricter than it says.
  EXPECT_NO_THROW(checkBox2dRange(sameRobots(1, 1.0 / kMaxBox2dArenaOverRadius, kMinBox2dMass_kg), kMinBox2dStep_s));
  EXPECT_NO_THROW(checkBox2dRange(sameRobots(1, 0.005, kMaxBox2dMass_kg)));
}

}  // namespace
}  // namespace swarm::engine

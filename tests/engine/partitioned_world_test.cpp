// PartitionedWorld: K Box2D worlds in strips, coupled by ghosts (docs/engine.md, "Partitioned world").
#include "engine_test_support.hpp"

#include <swarm/common/hash.hpp>
#include <swarm/common/parallel.hpp>
#include <swarm/engine/partitioned_world.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>

namespace swarm::engine {
namespace {

using testing::sameRobots;
using testing::Tracked;
using testing::TrackedWorld;
using testing::velocitiesToward;

constexpr double kInf = std::numeric_limits<double>::infinity();

PartitionOptions strips(int k, GhostMode ghosts = GhostMode::Dynamic) {
  PartitionOptions o;
  o.regions = k;
  o.ghosts = ghosts;
  return o;
}

// Restores the default pool's size when a test changes it.
struct ThreadCountGuard {
  int saved = defaultThreadCount();
  ~ThreadCountGuard() { setDefaultThreadCount(saved); }
};

// A crowd of n robots driven to the arena centre for `substeps` substeps (collisions everywhere,
// the centre on the cut of two strips).
template <class WorldT, class... Extra>
PointArray crowdToCentre(int n, double sigma, int substeps, std::uint64_t seed, Extra&&... extra) {
  WorldDescription d = sameRobots(n, 0.005, 0.01);
  d.noise.sigma_m2_per_s = sigma;
  Rng rng(31);
  Tracked<WorldT> tracked(d, sampleRobotPositions(d, {}, rng), seed, {20.0, 0.3}, 10.0, std::forward<Extra>(extra)...);
  PointArray v_ref(n, 2);
  for (int k = 0; k < substeps; ++k) {
    velocitiesToward(tracked.world.positions(), {0.5, 0.5}, 0.2, 0.02, v_ref);
    tracked.substep(v_ref, 0.002);
  }
  return tracked.world.positions();
}

// One strip is one Box2D world with the same bodies built in the same order: without noise (whose
// streams differ by design) it is World, bit for bit, through hundreds of collisions.
TEST(PartitionedWorld, OneRegionIsWorldBitForBitWithoutNoise) {
  const PointArray single = crowdToCentre<World>(400, 0.0, 600, 3);
  const PointArray one = crowdToCentre<PartitionedWorld>(400, 0.0, 600, 3, strips(1));
  EXPECT_EQ(hashArray(single), hashArray(one));
  EXPECT_EQ((single - one).cwiseAbs().maxCoeff(), 0.0);
}

// Robots far apart: each one's path depends on its own force and noise only, so it must be the
// same whichever strips it crossed (noise per robot and substep, state carried over migration,
// the PD tracker's derivative state kept by the caller per robot id).
TEST(PartitionedWorld, MigrationKeepsTheFullStateAndNoiseDoesNotDependOnRegions) {
  const int n = 60;
  WorldDescription d = sameRobots(n, 0.005, 0.01, {2.0, 1.0});
  d.noise.sigma_m2_per_s = 2e-5;
  PointArray start(n, 2);
  for (int i = 0; i < n; ++i) start.row(i) << 0.15 + 0.1 * (i % 10), 0.2 + 0.12 * (i / 10);
  PointArray v_ref(n, 2);
  v_ref.col(0).setConstant(0.4);  // everyone 0.6 m to the right: over one or two cuts
  v_ref.col(1).setZero();
  const auto run = [&](int k, std::int64_t* migrations) {
    PartitionOptions options = strips(k);
    options.rebalance_threshold = 1e9;  // the cuts stay: robots cross them
    Tracked<PartitionedWorld> t(d, start, 17, {20.0, 0.3}, kInf, options);
    for (int s = 0; s < 750; ++s) t.substep(v_ref, 0.002);
    if (migrations != nullptr) *migrations = t.world.stats().migrations;
    PointArray state(n, 4);
    state << t.world.positions(), t.world.velocities();
    return state;
  };
  std::int64_t migrations2 = 0, migrations3 = 0;
  const PointArray one = run(1, nullptr);
  const PointArray two = run(2, &migrations2);
  const PointArray three = run(3, &migrations3);
  EXPECT_GT(migrations2, 20);
  EXPECT_GT(migrations3, migrations2);
  EXPECT_EQ(hashArray(one), hashArray(two));
  EXPECT_EQ(hashArray(one), hashArray(three));
  EXPECT_GT((one.leftCols(2) - start).col(0).minCoeff(), 0.5);  // they did travel
}

TEST(PartitionedWorld, NoiseNormalsArePerRobotAndSubstep) {
  double a = 0, b = 0, c = 0, e = 0;
  PartitionedWorld::noiseNormals(5, 7, 100, a, b);
  PartitionedWorld::noiseNormals(5, 7, 100, c, e);
  EXPECT_EQ(a, c);
  EXPECT_EQ(b, e);
  PartitionedWorld::noiseNormals(5, 8, 100, c, e);
  EXPECT_NE(a, c);
  PartitionedWorld::noiseNormals(5, 7, 101, c, e);
  EXPECT_NE(a, c);
  // The world draws exactly these: a robot at rest after one substep of noise alone has
  // v = h F / m = kp sqrt(2 sigma h) n (Box2D's floats aside).
  WorldDescription d = sameRobots(3, 0.005, 0.01);
  d.noise.sigma_m2_per_s = 1e-4;
  PointArray start(3, 2);
  start << 0.2, 0.5, 0.5, 0.5, 0.8, 0.5;
  PartitionedWorld world(d, start, 11, strips(2));
  world.step(PointArray::Zero(3, 2), 0.002, 1);
  for (int i = 0; i < 3; ++i) {
    PartitionedWorld::noiseNormals(11, i, 0, a, b);
    const double gain = d.noise.tracker_gain_per_s * std::sqrt(2.0 * d.noise.sigma_m2_per_s * 0.002);
    EXPECT_NEAR(world.velocities()(i, 0), gain * a, 1e-6 * std::abs(gain * a) + 1e-9) << i;
    EXPECT_NEAR(world.velocities()(i, 1), gain * b, 1e-6 * std::abs(gain * b) + 1e-9) << i;
  }
  // Moments over robots x substeps.
  double sum = 0, sum2 = 0, cross = 0;
  const int robots = 200, substeps = 200;
  for (int i = 0; i < robots; ++i)
    for (int s = 0; s < substeps; ++s) {
      PartitionedWorld::noiseNormals(9, i, s, a, b);
      sum += a + b;
      sum2 += a * a + b * b;
      cross += a * b;
    }
  const double count = 2.0 * robots * substeps;
  EXPECT_NEAR(sum / count, 0.0, 0.01);
  EXPECT_NEAR(sum2 / count, 1.0, 0.01);
  EXPECT_NEAR(cross / (count / 2), 0.0, 0.01);
}

// The same seed and K give the same run for 1, 2 and 3 threads, with migrations and a rebalance.
TEST(PartitionedWorld, SameRunForOneTwoAndThreeThreads) {
  ThreadCountGuard guard;
  const int n = 600;
  WorldDescription d = sameRobots(n, 0.005, 0.01);
  d.noise.sigma_m2_per_s = 1e-4;
  Rng rng(12);
  const PointArray start = sampleRobotPositions(d, {}, rng);
  const auto run = [&](int threads, PartitionStats* stats) {
    setDefaultThreadCount(threads);
    Tracked<PartitionedWorld> t(d, start, 4, {20.0, 0.0}, 10.0, strips(3));
    PointArray v_ref(n, 2);
    for (int s = 0; s < 500; ++s) {  // all toward the left wall's middle: counts drift, cuts rebalance
      velocitiesToward(t.world.positions(), {0.1, 0.5}, 0.3, 0.05, v_ref);
      t.substep(v_ref, 0.002);
    }
    *stats = t.world.stats();
    return hashArray(t.world.positions()) ^ (hashArray(t.world.velocities()) << 1);
  };
  PartitionStats s1, s2, s3;
  const std::uint64_t h1 = run(1, &s1), h2 = run(2, &s2), h3 = run(3, &s3);
  std::printf("3 strips: %lld migrations, %lld rebalances (%lld robots moved by them), %.1f ghosts per substep\n",
              static_cast<long long>(s1.migrations), static_cast<long long>(s1.rebalances),
              static_cast<long long>(s1.rebalance_moves), static_cast<double>(s1.ghost_substeps) / s1.substeps);
  EXPECT_EQ(h1, h2);
  EXPECT_EQ(h1, h3);
  EXPECT_GT(s1.migrations, 50);
  EXPECT_GE(s1.rebalances, 1);
  EXPECT_EQ(s1.cuts_m, s3.cuts_m);
}

// Two robots driven head-on across the cut. Dynamic ghosts: each world solves the pair as the
// single world does, so the collision ends as in World; kinematic ghosts: each robot bounces off
// an immovable copy of the other. Neither passes through.
struct HeadOn {
  PointArray positions, velocities;
  double closest_m;
};

template <class WorldT, class... Extra>
HeadOn headOn(Extra&&... extra) {
  WorldDescription d = sameRobots(2, 0.005, 0.01, {1.0, 0.5});
  PointArray start(2, 2);
  start << 0.44, 0.25, 0.56, 0.25;  // one each side of x = 0.5
  Tracked<WorldT> t(d, start, 1, {20.0, 0.0}, kInf, std::forward<Extra>(extra)...);
  PointArray v_ref(2, 2);
  v_ref << 0.5, 0.0, -0.5, 0.0;
  double closest = 1.0;
  for (int s = 0; s < 200; ++s) {
    t.substep(v_ref, 0.001);
    closest = std::min(closest, (t.world.positions().row(1) - t.world.positions().row(0)).norm());
  }
  return {t.world.positions(), t.world.velocities(), closest};
}

TEST(PartitionedWorld, GhostsMakeContactsAcrossTheCutReal) {
  const HeadOn single = headOn<World>();
  const HeadOn dynamic = headOn<PartitionedWorld>(strips(2));
  const HeadOn kinematic = headOn<PartitionedWorld>(strips(2, GhostMode::Kinematic));
  const double r = 0.005;
  std::printf("head-on across the cut: closest %.5f / %.5f / %.5f m (single / dynamic / kinematic), "
              "final gap %.5f / %.5f / %.5f m\n",
              single.closest_m, dynamic.closest_m, kinematic.closest_m,
              single.positions(1, 0) - single.positions(0, 0), dynamic.positions(1, 0) - dynamic.positions(0, 0),
              kinematic.positions(1, 0) - kinematic.positions(0, 0));
  for (const HeadOn* h : {&single, &dynamic, &kinematic}) {
    EXPECT_GT(h->closest_m, 2 * r * 0.95);             // no pass-through, at most 5% overlap
    EXPECT_LT(h->positions(0, 0), h->positions(1, 0));  // each on its own side
  }
  for (const HeadOn* h : {&single, &dynamic})  // pressed together and at rest
    EXPECT_NEAR(h->positions(1, 0) - h->positions(0, 0), 2 * r, 0.1 * r);
  EXPECT_LT((dynamic.positions - single.positions).cwiseAbs().maxCoeff(), 1e-3 * r);
  // Kinematic ghosts: each robot is pushed back by a copy that does not yield, so the pressed pair
  // keeps bouncing apart instead of settling (docs/engine.md).
  EXPECT_GT(kinematic.positions(1, 0) - kinematic.positions(0, 0), 2.5 * r);
}

// Two robots pressed against the bottom and top walls slide along them, one in each strip, across
// the joints of the strips' wall boxes (16 a wall, ~6.5 cm each here): they must slide as along the
// single World's whole wall boxes (a gap or a step at a joint would drop, lift or stop them).
template <class WorldT, class... Extra>
std::pair<PointArray, double> slideAlongWalls(Extra&&... extra) {
  const double r = 0.005;
  const WorldDescription d = sameRobots(2, r, 0.01);
  PointArray start(2, 2);
  start << 0.05, r + 1e-4, 0.95, 1.0 - r - 1e-4;
  Tracked<WorldT> t(d, start, 1, {20.0, 0.3}, 10.0, std::forward<Extra>(extra)...);
  PointArray v_ref(2, 2);
  v_ref << 0.2, -0.05, -0.2, 0.05;  // along the wall, and into it
  double off_wall = 0.0;  // the largest distance from resting on the wall
  for (int k = 0; k < 850; ++k) {  // 0.34 m of sliding: five joints each
    t.substep(v_ref, 0.002);
    const PointArray& x = t.world.positions();
    off_wall = std::max({off_wall, std::abs(x(0, 1) - r), std::abs(1.0 - r - x(1, 1))});
  }
  return {t.world.positions(), off_wall};
}

TEST(PartitionedWorld, RobotsSlideAlongTheStripsWallPiecesAsAlongOneWall) {
  const auto [single, single_off] = slideAlongWalls<World>();
  const auto [pieces, pieces_off] = slideAlongWalls<PartitionedWorld>(strips(2));
  std::printf("slide along the walls: x %.6f / %.6f and %.6f / %.6f m, off the wall at most %.2e / %.2e m "
              "(World / two strips)\n",
              single(0, 0), pieces(0, 0), single(1, 0), pieces(1, 0), single_off, pieces_off);
  EXPECT_GT(single(0, 0), 0.35);  // it did slide across the joints
  EXPECT_LT(single(1, 0), 0.65);
  EXPECT_LT((pieces - single).cwiseAbs().maxCoeff(), 1e-3 * 0.005);
  EXPECT_LT(pieces_off, 0.02 * 0.005);
}

// The same collision in free flight (no tracker, restitution 0.1): what each ghost mode does to the
// impulse. One world: the pair leaves at -+0.05 m/s. Dynamic ghosts: the same. Kinematic ghosts:
// each robot meets a copy that does not yield: v = -0.5 - 0.1 x 1.0 = -0.6 m/s each (energy gained).
template <class WorldT, class... Extra>
PointArray freeHeadOn(Extra&&... extra) {
  const WorldDescription d = sameRobots(2, 0.005, 0.01, {1.0, 0.5});
  PointArray start(2, 2);
  start << 0.47, 0.25, 0.53, 0.25;
  WorldT world(d, start, 1, std::forward<Extra>(extra)...);
  const double h = 0.001;
  PointArray kick(2, 2);
  kick << 0.01 * 0.5 / h, 0.0, -0.01 * 0.5 / h, 0.0;  // one substep to +-0.5 m/s
  world.step(kick, h, 1);
  world.step(PointArray::Zero(2, 2), h, 100);  // they meet after ~0.04 s
  return world.velocities();
}

TEST(PartitionedWorld, DynamicGhostsConserveMomentumKinematicGhostsDoNot) {
  const PointArray single = freeHeadOn<World>();
  const PointArray dynamic = freeHeadOn<PartitionedWorld>(strips(2));
  const PointArray kinematic = freeHeadOn<PartitionedWorld>(strips(2, GhostMode::Kinematic));
  std::printf("free head-on at +-0.5 m/s, velocities after: single %.4f %.4f, dynamic ghosts %.4f %.4f, "
              "kinematic ghosts %.4f %.4f m/s\n",
              single(0, 0), single(1, 0), dynamic(0, 0), dynamic(1, 0), kinematic(0, 0), kinematic(1, 0));
  EXPECT_NEAR(single(0, 0), -0.05, 0.01);  // restitution 0.1
  EXPECT_NEAR(single(0, 0) + single(1, 0), 0.0, 1e-6);
  EXPECT_LT((dynamic - single).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT(kinematic(0, 0), -0.4);  // bounced off an immovable copy
  EXPECT_GT(kinematic(1, 0), 0.4);
}

// A robot frozen on a cut blocks robots from both strips.
TEST(PartitionedWorld, FrozenRobotOnTheCutBlocksBothSides) {
  WorldDescription d = sameRobots(3, 0.005, 0.01, {1.0, 0.5});
  d.noise.sigma_m2_per_s = 1e-5;
  PointArray start(3, 2);
  start << 0.3, 0.25, 0.5, 0.25, 0.7, 0.25;
  Tracked<PartitionedWorld> t(d, start, 2, {20.0, 0.0}, kInf, strips(2));
  t.world.freezeRobot(1);
  t.world.freezeRobot(1);
  EXPECT_TRUE(t.world.isFrozen(1));
  PointArray v_ref(3, 2);
  v_ref << 0.3, 0.0, 0.0, 0.0, -0.3, 0.0;
  const Vec2 frozen_at = t.world.positions().row(1).transpose();
  double closest = 1.0;
  for (int s = 0; s < 1500; ++s) {
    t.substep(v_ref, 0.001);
    for (int i : {0, 2}) closest = std::min(closest, (t.world.positions().row(i) - t.world.positions().row(1)).norm());
  }
  EXPECT_EQ(Vec2(t.world.positions().row(1).transpose()), frozen_at);
  EXPECT_EQ(t.world.velocities().row(1).squaredNorm(), 0.0);
  EXPECT_GT(closest, 2 * 0.005 * 0.95);  // blocked (they may slide round it, as in World)
  EXPECT_LT(closest, 2 * 0.005 * 1.05);  // and they reached it
}

// Contacts are counted once: a pair across the cut in the strip that owns the lower id. Robots in
// two rows exactly touching, no force: after one step both worlds see the same touching pairs.
TEST(PartitionedWorld, ContactsAcrossTheCutCountedOnce) {
  const int n = 80;
  WorldDescription d = sameRobots(n, 0.005, 0.01);
  PointArray start(n, 2);
  for (int i = 0; i < n; ++i) start.row(i) << 0.3 + 0.01 * (i % 40), 0.5 + 0.01 * (i / 40);
  World single(d, start, 1);
  PartitionedWorld parts(d, start, 1, strips(2));
  const PointArray zero = PointArray::Zero(n, 2);
  single.step(zero, 0.001, 1);
  parts.step(zero, 0.001, 1);
  std::printf("touching rows: %d pairs in one world, %d in two strips (%d ghosts)\n", single.contacts().touching_pairs,
              parts.contacts().touching_pairs, parts.ghostCount());
  EXPECT_GT(parts.ghostCount(), 0);
  EXPECT_GT(single.contacts().touching_pairs, 20);
  EXPECT_EQ(parts.contacts().touching_pairs, single.contacts().touching_pairs);
  EXPECT_NEAR(parts.contacts().max_penetration_m, single.contacts().max_penetration_m, 1e-9);
}

TEST(PartitionedWorld, BadInputAndBrokenCalls) {
  const WorldDescription d = sameRobots(4, 0.005, 0.01);
  PointArray start(4, 2);
  start << 0.2, 0.2, 0.4, 0.4, 0.6, 0.6, 0.8, 0.8;
  const int most = PartitionedWorld::maxRegions(d, PartitionOptions{});
  EXPECT_GE(most, 8);  // 1 m across, strips of 2 x 2 diameters (4 cm) or Box2D's step reach (2.6 units)
  EXPECT_THROW(PartitionedWorld(d, start, 1, strips(most + 1)), InputError);
  EXPECT_THROW(PartitionedWorld(d, start, 1, strips(0)), InputError);
  try {
    PartitionedWorld(d, start, 1, strips(most + 1));
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("physics-regions"), std::string::npos) << e.what();
  }
  PartitionedWorld w(d, start, 1, strips(2));
  EXPECT_THROW(w.step(PointArray::Zero(3, 2), 0.001, 1), ContractError);
  EXPECT_THROW(w.step(PointArray::Zero(4, 2), 0.0, 1), ContractError);
  EXPECT_THROW(w.freezeRobot(4), ContractError);
  EXPECT_THROW(w.regionOf(-1), ContractError);
  EXPECT_EQ(w.regionOf(0), 0);
  EXPECT_EQ(w.regionOf(3), 1);
  EXPECT_DOUBLE_EQ(w.maxSafeSpeed(0.001), World(d, start, 1).maxSafeSpeed(0.001));
  EXPECT_EQ(PartitionedWorld::autoRegions(d), 1);  // 4 robots: one world
}

// One strip per 2,500 robots, each at least 25 ghost margins (50 diameters) wide, from the swarm and the
// arena alone (the thread count has no way in; Box2dPlantRegions.DefaultStrips... runs it on 1-3 threads).
TEST(PartitionedWorld, AutoRegionsFromTheRobotCountAndTheArenaOnly) {
  // 1 cm robots at the paper's area fraction: a side of sqrt(N / 1024) m, strips of at least 0.5 m.
  const auto paper = [](int robots) {
    const double side = std::sqrt(robots / 1024.0);
    return sameRobots(robots, 0.005, 0.01, {side, side});
  };
  EXPECT_EQ(PartitionedWorld::autoRegions(paper(1024)), 1);  // the paper's runs: one world
  EXPECT_EQ(PartitionedWorld::autoRegions(paper(4999)), 1);
  EXPECT_EQ(PartitionedWorld::autoRegions(paper(5000)), 2);
  EXPECT_EQ(PartitionedWorld::autoRegions(paper(7500)), 3);
  EXPECT_EQ(PartitionedWorld::autoRegions(paper(10000)), 4);    // 3.125 m: 6 wide enough, 4 by count
  EXPECT_EQ(PartitionedWorld::autoRegions(paper(100000)), 19);  // 9.88 m: 40 by count, 19 wide enough
  EXPECT_EQ(PartitionedWorld::autoRegions(paper(1000000)), 62);  // 31.25 m
  // Width, not count, in a dense arena: 10,000 robots on 1.9 m (area fraction 0.22) take 3 strips.
  EXPECT_EQ(PartitionedWorld::autoRegions(sameRobots(10000, 0.005, 0.01, {1.9, 1.9})), 3);
  // Larger robots need wider strips: 2 cm robots on 3.125 m, one strip per 2 m at most.
  EXPECT_EQ(PartitionedWorld::autoRegions(sameRobots(10000, 0.02, 0.01, {3.125, 3.125})), 1);
}

}  // namespace
}  // namespace swarm::engine

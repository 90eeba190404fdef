#include "engine_test_support.hpp"

#include <swarm/engine/placement.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace swarm::engine {
namespace {

using testing::sameRobots;

WorldDescription withObstacles(int robots, double radius_m) {
  WorldDescription d = sameRobots(robots, radius_m, 0.01);
  for (std::size_t i = 0; i < d.robots.size(); i += 4) d.robots[i].radius_m = 2.0 * radius_m;
  d.obstacles.push_back(CircleObstacle{{0.3, 0.7}, 0.1});
  d.obstacles.push_back(BoxObstacle{{0.7, 0.3}, {0.15, 0.05}, 0.7});
  d.obstacles.push_back(PolygonObstacle{{{0.6, 0.6}, {0.85, 0.62}, {0.8, 0.85}, {0.62, 0.8}}});
  return d;
}

// Independent clearance checks (not the engine's signed distances): a disc is clear of a shape
// when none of 64 points on its rim, nor its centre, lies inside the shape.
bool pointInBox(const BoxObstacle& b, const Vec2& p) {
  const Vec2 q = p - b.center_m;
  const double c = std::cos(b.angle_rad), s = std::sin(b.angle_rad);
  return std::abs(c * q.x() + s * q.y()) < b.half_extents_m.x() &&
         std::abs(-s * q.x() + c * q.y()) < b.half_extents_m.y();
}
bool pointInPolygon(const std::vector<Vec2>& v, const Vec2& p) {  // crossing number
  bool inside = false;
  for (std::size_t i = 0, j = v.size() - 1; i < v.size(); j = i++)
    if ((v[i].y() > p.y()) != (v[j].y() > p.y()) &&
        p.x() < (v[j].x() - v[i].x()) * (p.y() - v[i].y()) / (v[j].y() - v[i].y()) + v[i].x())
      inside = !inside;
  return inside;
}
bool discTouchesObstacle(const Obstacle& o, const Vec2& c, double r) {
  for (int k = 0; k <= 64; ++k) {
    const double a = 2.0 * std::numbers::pi * k / 64;
    const Vec2 p = k == 64 ? c : Vec2(c + r * Vec2(std::cos(a), std::sin(a)));
    if (const auto* circle = std::get_if<CircleObstacle>(&o)) {
      if ((p - circle->center_m).norm() < circle->radius_m) return true;
    } else if (const auto* box = std::get_if<BoxObstacle>(&o)) {
      if (pointInBox(*box, p)) return true;
    } else if (pointInPolygon(std::get<PolygonObstacle>(o).vertices_m, p)) {
      return true;
    }
  }
  return false;
}

void expectValidPlacement(const WorldDescription& d, const PointArray& p) {
  ASSERT_EQ(p.rows(), static_cast<Eigen::Index>(d.robots.size()));
  const int n = static_cast<int>(p.rows());
  for (int i = 0; i < n; ++i) {
    const double r = d.robots[i].radius_m;
    EXPECT_GE(p(i, 0), r);
    EXPECT_LE(p(i, 0), d.arena.width_m - r);
    EXPECT_GE(p(i, 1), r);
    EXPECT_LE(p(i, 1), d.arena.height_m - r);
    for (const Obstacle& o : d.obstacles)
      EXPECT_FALSE(discTouchesObstacle(o, p.row(i).transpose(), r)) << "robot " << i;
    for (int j = 0; j < i; ++j)  // brute force, the reference for the spatial hash
      EXPECT_GE((p.row(i) - p.row(j)).norm(), r + d.robots[j].radius_m) << i << " vs " << j;
  }
}

TEST(Placement, UniformPlacementHasNoOverlapsAndAvoidsObstacles) {
  const WorldDescription d = withObstacles(1500, 0.006);  // area fraction ~0.3 of the free area
  Rng rng(1);
  const PointArray p = sampleRobotPositions(d, {}, rng);
  expectValidPlacement(d, p);
  EXPECT_NO_THROW(checkRobotPositions(d, p));
}

TEST(Placement, IsSeeded) {
  const WorldDescription d = withObstacles(200, 0.01);
  Rng a(5), b(5), c(6);
  const PointArray pa = sampleRobotPositions(d, {}, a);
  EXPECT_EQ(pa, sampleRobotPositions(d, {}, b));
  EXPECT_NE(pa, sampleRobotPositions(d, {}, c));
}

TEST(Placement, FollowsTheDensity) {
  // Density proportional to x on [0, 1]: mean x is 2/3 (minus a little for the wall margin).
  const WorldDescription d = sameRobots(3000, 0.001, 0.01);
  Rng rng(2);
  const PointArray p = sampleRobotPositions(d, [](const Vec2& q) { return q.x(); }, rng);
  EXPECT_NEAR(p.col(0).mean(), 2.0 / 3.0, 0.015);
  EXPECT_NEAR(p.col(1).mean(), 0.5, 0.015);
  // A density with support in the left quarter only.
  const PointArray left = sampleRobotPositions(
      d, [](const Vec2& q) { return q.x() < 0.25 ? 1.0 : 0.0; }, rng);
  EXPECT_LT(left.col(0).maxCoeff(), 0.25);
}

TEST(Placement, ImpossiblePlacementThrowsSayingHowManyWerePlaced) {
  // 0.7 of the area passes validation but is beyond random sequential packing (~0.55).
  WorldDescription d = sameRobots(150, 0.01, 0.01);
  for (auto& robot : d.robots) robot.radius_m = std::sqrt(0.7 / (150 * std::numbers::pi));
  Rng rng(3);
  try {
    sampleRobotPositions(d, {}, rng);
    FAIL() << "placed robots at 0.7 area fraction";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("of 150"), std::string::npos) << e.what();
  }
  // A density whose support is too small: centres in x < 0.03 fit two columns of 50, not 100.
  const WorldDescription few = sameRobots(100, 0.01, 0.01);
  EXPECT_THROW(sampleRobotPositions(few, [](const Vec2& q) { return q.x() < 0.03 ? 1.0 : 0.0; }, rng),
               InputError);
  // Bad densities.
  EXPECT_THROW(sampleRobotPositions(few, [](const Vec2&) { return 0.0; }, rng), InputError);
  EXPECT_THROW(sampleRobotPositions(few, [](const Vec2&) { return -1.0; }, rng), InputError);
}

TEST(CheckRobotPositions, RejectsEachKindOfBadPosition) {
  const WorldDescription d = withObstacles(3, 0.01);  // radii 0.02, 0.01, 0.01
  PointArray p(3, 2);
  p << 0.1, 0.1, 0.5, 0.5, 0.9, 0.9;
  EXPECT_NO_THROW(checkRobotPositions(d, p));
  auto expectMessage = [&](PointArray bad, const std::string& text) {
    try {
      checkRobotPositions(d, bad);
      ADD_FAILURE() << "accepted; expected " << text;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
    }
  };
  PointArray overlap = p;
  overlap.row(2) << 0.515, 0.5;
  expectMessage(overlap, "robot 2");
  PointArray outside = p;
  outside.row(0) << 0.01, 0.5;  // radius 0.02 pokes through the wall
  expectMessage(outside, "robot 0");
  PointArray in_obstacle = p;
  in_obstacle.row(1) << 0.3, 0.7;
  expectMessage(in_obstacle, "obstacles[0]");
  PointArray nan = p;
  nan(1, 1) = std::nan("");
  expectMessage(nan, "robot 1");
  expectMessage(PointArray::Zero(2, 2), "rows");
  // Exactly touching is allowed.
  PointArray touching = p;
  touching.row(2) << 0.52, 0.5;
  EXPECT_NO_THROW(checkRobotPositions(d, touching));
}

}  // namespace
}  // namespace swarm::engine

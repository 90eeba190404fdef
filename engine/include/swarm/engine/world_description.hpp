// A plain, validated description of a physical world, in scenario units
// (metres, kilograms, seconds). Nothing here knows Box2D.
#pragma once

#include <swarm/common/types.hpp>

#include <functional>
#include <variant>
#include <vector>

namespace swarm::engine {

struct Arena {
  double width_m = 1.0;   // x in [0, width_m]
  double height_m = 1.0;  // y in [0, height_m]
};

struct CircleObstacle {
  Vec2 center_m{0.5, 0.5};
  double radius_m = 0.1;
};

// A box, rotated by angle_rad about its centre (0 = axis-aligned).
struct BoxObstacle {
  Vec2 center_m{0.5, 0.5};
  Vec2 half_extents_m{0.1, 0.1};
  double angle_rad = 0.0;
};

// A convex polygon, vertices in either winding order, 3 to 8 vertices (Box2D's limit).
struct PolygonObstacle {
  std::vector<Vec2> vertices_m;
};

using Obstacle = std::variant<CircleObstacle, BoxObstacle, PolygonObstacle>;

struct RobotBody {
  double radius_m = 0.005;
  double mass_kg = 0.01;
  double friction = 0.3;     // Coulomb coefficient, dimensionless, >= 0
  double restitution = 0.1;  // dimensionless, in [0, 1]
};

// Engine-side actuator noise: a white force disturbance on every free robot, calibrated so
// that a robot whose tracker holds velocity 0 diffuses with coefficient sigma
// (MSD = 4 sigma t in 2-D). Calibration needs the tracker's proportional gain, because a force
// disturbance's long-run displacement is set by the loop's DC gain 1/kp (docs/engine.md).
struct ActuatorNoise {
  double sigma_m2_per_s = 0.0;
  double tracker_gain_per_s = 20.0;  // the PD tracker's kp
};

struct SolverSettings {
  int velocity_iterations = 8;
  int position_iterations = 3;
};

struct WorldDescription {
  Arena arena;
  std::vector<Obstacle> obstacles;
  std::vector<RobotBody> robots;  // one entry per robot: mixed sizes are allowed
  ActuatorNoise noise;
  SolverSettings solver;
};

// Throws InputError naming the field, the value and the allowed range: non-positive or
// non-finite sizes and masses, an arena of zero area, an obstacle not inside the arena,
// a degenerate or non-convex polygon, total robot disc area above 0.8 of the free area.
void validateDescription(const WorldDescription& description);

// Geometry queries, no Box2D (used for placement, target masking and tests).
// True when the point lies inside the obstacle grown by margin_m.
bool isInsideObstacle(const Obstacle& obstacle, const Vec2& point_m, double margin_m = 0.0);
bool isInsideAnyObstacle(const WorldDescription& description, const Vec2& point_m,
                         double margin_m = 0.0);
// Signed distance (m) from the point to the obstacle's boundary, negative inside (a disc of radius r
// at the point overlaps the obstacle by r - distance when that is positive).
double signedDistanceToObstacle(const Obstacle& obstacle, const Vec2& point_m);
// Whether the segment from a to b passes through the obstacle (line of sight; no Box2D).
bool segmentMeetsObstacle(const Obstacle& obstacle, const Vec2& a_m, const Vec2& b_m);
bool segmentMeetsAnyObstacle(const WorldDescription& description, const Vec2& a_m, const Vec2& b_m);
// Area of one obstacle (m^2) and of the arena minus all obstacles (obstacles assumed disjoint).
double obstacleArea(const Obstacle& obstacle);
double freeArea(const WorldDescription& description);

}  // namespace swarm::engine

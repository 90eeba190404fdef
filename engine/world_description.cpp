#include "internal.hpp"

#include <swarm/engine/world_description.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <vector>

namespace swarm::engine {
namespace detail {

double internalScale(const WorldDescription& description) {
  std::vector<double> radii;
  radii.reserve(description.robots.size());
  for (const RobotBody& robot : description.robots) radii.push_back(robot.radius_m);
  std::sort(radii.begin(), radii.end());
  const std::size_t n = radii.size();
  const double median = n % 2 == 1 ? radii[n / 2] : 0.5 * (radii[n / 2 - 1] + radii[n / 2]);
  return 0.5 / median;
}

std::string formatPoint(const Vec2& point) {
  std::ostringstream out;  // not "(" + string: GCC 12's -Wrestrict misfires on that at -O3
  out.precision(6);
  out << '(' << point.x() << ", " << point.y() << ')';
  return out.str();
}

}  // namespace detail

namespace {

using detail::formatPoint;

// Box2D welds polygon vertices closer than 0.5 * b2_linearSlop = 0.0025 internal units, i.e.
// 0.5% of the median robot radius; require edges of at least 1% so the hull never collapses.
constexpr double kMinPolygonEdgeOverMedianRadius = 0.01;
constexpr double kMaxDiscAreaOverFreeArea = 0.8;

[[noreturn]] void reject(const std::string& field, const std::string& value,
                         const std::string& allowed) {
  throw InputError(field + " = " + value + ": " + allowed);
}

void requireFinitePositive(const std::string& field, double value, const std::string& unit) {
  if (!std::isfinite(value) || value <= 0.0)
    reject(field, formatNumber(value) + unit, "must be finite and > 0");
}

void requireFinitePoint(const std::string& field, const Vec2& point) {
  if (!point.allFinite()) reject(field, formatPoint(point), "must be finite");
}

double cross(const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); }

// Shoelace: positive for counter-clockwise vertices.
double signedPolygonArea(const std::vector<Vec2>& vertices) {
  double twice_area = 0.0;
  for (std::size_t i = 0; i < vertices.size(); ++i)
    twice_area += cross(vertices[i], vertices[(i + 1) % vertices.size()]);
  return 0.5 * twice_area;
}

Vec2 rotate(const Vec2& v, double angle_rad) {
  const double c = std::cos(angle_rad);
  const double s = std::sin(angle_rad);
  return Vec2(c * v.x() - s * v.y(), s * v.x() + c * v.y());
}

std::vector<Vec2> boxCorners(const BoxObstacle& box) {
  std::vector<Vec2> corners;
  for (const Vec2& sign : {Vec2(-1, -1), Vec2(1, -1), Vec2(1, 1), Vec2(-1, 1)})
    corners.push_back(box.center_m + rotate(sign.cwiseProduct(box.half_extents_m), box.angle_rad));
  return corners;
}

double distanceToSegment(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
  return (p - (a + t * ab)).norm();
}

// Signed distance (m) from the point to the obstacle's boundary, negative inside.
double signedDistance(const CircleObstacle& circle, const Vec2& p) {
  return (p - circle.center_m).norm() - circle.radius_m;
}

double signedDistance(const BoxObstacle& box, const Vec2& p) {
  const Vec2 local = rotate(p - box.center_m, -box.angle_rad);
  const Vec2 d = local.cwiseAbs() - box.half_extents_m;
  return d.cwiseMax(0.0).norm() + std::min(std::max(d.x(), d.y()), 0.0);
}

double signedDistance(const PolygonObstacle& polygon, const Vec2& p) {
  const std::vector<Vec2>& v = polygon.vertices_m;
  if (v.size() < 3) return std::numeric_limits<double>::infinity();  // unvalidated: no interior
  const double orientation = signedPolygonArea(v) >= 0.0 ? 1.0 : -1.0;
  double max_plane_distance = -std::numeric_limits<double>::infinity();
  double min_edge_distance = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < v.size(); ++i) {
    const Vec2& a = v[i];
    const Vec2& b = v[(i + 1) % v.size()];
    const Vec2 edge = b - a;
    const Vec2 outward = orientation * Vec2(edge.y(), -edge.x()).normalized();
    max_plane_distance = std::max(max_plane_distance, outward.dot(p - a));
    min_edge_distance = std::min(min_edge_distance, distanceToSegment(p, a, b));
  }
  return max_plane_distance <= 0.0 ? max_plane_distance : min_edge_distance;
}

void requireInsideArena(const std::string& field, const std::vector<Vec2>& points,
                        const Arena& arena) {
  for (const Vec2& p : points) {
    if (p.x() < 0.0 || p.x() > arena.width_m || p.y() < 0.0 || p.y() > arena.height_m)
      reject(field, "extends to " + formatPoint(p),
             "obstacles must lie inside the arena [0, " + formatNumber(arena.width_m) +
                 "] x [0, " + formatNumber(arena.height_m) + "] m");
  }
}

void validatePolygon(const std::string& field, const PolygonObstacle& polygon, const Arena& arena,
                     double median_radius_m) {
  const std::vector<Vec2>& v = polygon.vertices_m;
  const int count = static_cast<int>(v.size());
  if (count < 3 || count > 8)
    reject(field, std::to_string(count) + " vertices", "need 3 to 8 (Box2D's limit)");
  for (int i = 0; i < count; ++i) requireFinitePoint(field + "[" + std::to_string(i) + "]", v[i]);
  requireInsideArena(field, v, arena);
  const double min_edge_m = kMinPolygonEdgeOverMedianRadius * median_radius_m;
  const double orientation = signedPolygonArea(v) >= 0.0 ? 1.0 : -1.0;
  double turning_rad = 0.0;
  for (int i = 0; i < count; ++i) {
    const Vec2 e1 = v[(i + 1) % count] - v[i];
    const Vec2 e2 = v[(i + 2) % count] - v[(i + 1) % count];
    if (e1.norm() < min_edge_m)
      reject(field, "edge " + std::to_string(i) + " of length " + formatNumber(e1.norm()) + " m",
             "degenerate: edges must be >= " + formatNumber(min_edge_m) +
                 " m (1% of the median robot radius)");
    // Strict convexity: every turn has the polygon's orientation (collinear counts as degenerate).
    const double turn = orientation * cross(e1, e2);
    if (!(turn > 1e-9 * e1.norm() * e2.norm()))
      reject(field, "vertex " + std::to_string((i + 1) % count) + " at " +
                        formatPoint(v[(i + 1) % count]),
             "polygon must be strictly convex (no reflex, collinear or repeated vertices)");
    turning_rad += std::atan2(turn, e1.dot(e2));
  }
  // All turns one way but winding twice (a pentagram) is not a simple convex polygon.
  if (std::abs(turning_rad - 2.0 * std::numbers::pi) > 1e-6)
    reject(field, "total turning " + formatNumber(turning_rad) + " rad",
           "polygon must be simple and convex (total turning 2 pi)");
}

void validateObstacle(const std::string& field, const Obstacle& obstacle, const Arena& arena,
                      double median_radius_m) {
  if (const auto* circle = std::get_if<CircleObstacle>(&obstacle)) {
    requireFinitePoint(field + ".center_m", circle->center_m);
    requireFinitePositive(field + ".radius_m", circle->radius_m, " m");
    const Vec2 r(circle->radius_m, circle->radius_m);
    requireInsideArena(field, {circle->center_m - r, circle->center_m + r}, arena);
  } else if (const auto* box = std::get_if<BoxObstacle>(&obstacle)) {
    requireFinitePoint(field + ".center_m", box->center_m);
    requireFinitePositive(field + ".half_extents_m.x", box->half_extents_m.x(), " m");
    requireFinitePositive(field + ".half_extents_m.y", box->half_extents_m.y(), " m");
    if (!std::isfinite(box->angle_rad))
      reject(field + ".angle_rad", formatNumber(box->angle_rad), "must be finite");
    requireInsideArena(field, boxCorners(*box), arena);
  } else {
    validatePolygon(field + ".vertices_m", std::get<PolygonObstacle>(obstacle), arena,
                    median_radius_m);
  }
}

void validateRobot(const std::string& field, const RobotBody& robot, const Arena& arena) {
  requireFinitePositive(field + ".radius_m", robot.radius_m, " m");
  requireFinitePositive(field + ".mass_kg", robot.mass_kg, " kg");
  if (!std::isfinite(robot.friction) || robot.friction < 0.0)
    reject(field + ".friction", formatNumber(robot.friction), "must be finite and >= 0");
  if (!std::isfinite(robot.restitution) || robot.restitution < 0.0 || robot.restitution > 1.0)
    reject(field + ".restitution", formatNumber(robot.restitution), "must be in [0, 1]");
  const double smaller_side_m = std::min(arena.width_m, arena.height_m);
  if (2.0 * robot.radius_m > smaller_side_m)
    reject(field + ".radius_m", formatNumber(robot.radius_m) + " m",
           "diameter must fit the arena's smaller side, radius <= " +
               formatNumber(0.5 * smaller_side_m) + " m");
}

}  // namespace

void validateDescription(const WorldDescription& description) {
  const Arena& arena = description.arena;
  requireFinitePositive("arena.width_m", arena.width_m, " m");
  requireFinitePositive("arena.height_m", arena.height_m, " m");

  if (description.robots.empty()) reject("robots", "0 robots", "need at least 1");
  double disc_area_m2 = 0.0;
  for (std::size_t i = 0; i < description.robots.size(); ++i) {
    const RobotBody& robot = description.robots[i];
    validateRobot("robots[" + std::to_string(i) + "]", robot, arena);
    disc_area_m2 += std::numbers::pi * robot.radius_m * robot.radius_m;
  }

  const double median_radius_m = 0.5 / detail::internalScale(description);
  for (std::size_t i = 0; i < description.obstacles.size(); ++i)
    validateObstacle("obstacles[" + std::to_string(i) + "]", description.obstacles[i], arena,
                     median_radius_m);

  const double free_m2 = freeArea(description);
  if (!(disc_area_m2 <= kMaxDiscAreaOverFreeArea * free_m2))
    reject("robots", "total disc area " + formatNumber(disc_area_m2) + " m^2 (" +
                         formatNumber(disc_area_m2 / free_m2) + " of the free area " +
                         formatNumber(free_m2) + " m^2)",
           "must be at most " + formatNumber(kMaxDiscAreaOverFreeArea) + " of the free area");

  const ActuatorNoise& noise = description.noise;
  if (!std::isfinite(noise.sigma_m2_per_s) || noise.sigma_m2_per_s < 0.0)
    reject("noise.sigma_m2_per_s", formatNumber(noise.sigma_m2_per_s) + " m^2/s",
           "must be finite and >= 0");
  requireFinitePositive("noise.tracker_gain_per_s", noise.tracker_gain_per_s, " 1/s");

  const SolverSettings& solver = description.solver;
  if (solver.velocity_iterations < 1)
    reject("solver.velocity_iterations", std::to_string(solver.velocity_iterations),
           "must be >= 1");
  if (solver.position_iterations < 1)
    reject("solver.position_iterations", std::to_string(solver.position_iterations),
           "must be >= 1");
}

double signedDistanceToObstacle(const Obstacle& obstacle, const Vec2& point_m) {
  return std::visit([&](const auto& shape) { return signedDistance(shape, point_m); }, obstacle);
}

bool isInsideObstacle(const Obstacle& obstacle, const Vec2& point_m, double margin_m) {
  const double distance_m =
      std::visit([&](const auto& shape) { return signedDistance(shape, point_m); }, obstacle);
  return distance_m < margin_m;
}

bool isInsideAnyObstacle(const WorldDescription& description, const Vec2& point_m,
                         double margin_m) {
  return std::any_of(description.obstacles.begin(), description.obstacles.end(),
                     [&](const Obstacle& o) { return isInsideObstacle(o, point_m, margin_m); });
}

namespace {

// Whether segment a-b meets the convex polygon (either winding): Cyrus-Beck clipping of the
// segment's parameter range [0, 1] against every edge's half-plane.
bool segmentMeetsConvexPolygon(const std::vector<Vec2>& vertices, const Vec2& a, const Vec2& b) {
  const double orientation = signedPolygonArea(vertices) >= 0.0 ? 1.0 : -1.0;  // +1 counter-clockwise
  const Vec2 d = b - a;
  double t0 = 0.0, t1 = 1.0;
  for (std::size_t k = 0; k < vertices.size(); ++k) {
    const Vec2& p = vertices[k];
    const Vec2& q = vertices[(k + 1) % vertices.size()];
    // Inside is where orientation * cross(q - p, x - p) >= 0.
    const Vec2 e = q - p;
    const double start = orientation * (e.x() * (a.y() - p.y()) - e.y() * (a.x() - p.x()));
    const double rate = orientation * (e.x() * d.y() - e.y() * d.x());
    if (rate == 0.0) {
      if (start < 0.0) return false;  // parallel and outside this edge
      continue;
    }
    const double t = -start / rate;
    if (rate > 0.0) t0 = std::max(t0, t);  // entering
    else t1 = std::min(t1, t);             // leaving
    if (t0 > t1) return false;
  }
  return true;
}

}  // namespace

bool segmentMeetsObstacle(const Obstacle& obstacle, const Vec2& a_m, const Vec2& b_m) {
  if (const auto* circle = std::get_if<CircleObstacle>(&obstacle)) {
    const Vec2 d = b_m - a_m;
    const double length2 = d.squaredNorm();
    const double t = length2 > 0.0 ? std::clamp((circle->center_m - a_m).dot(d) / length2, 0.0, 1.0) : 0.0;
    return (a_m + t * d - circle->center_m).norm() < circle->radius_m;
  }
  if (const auto* box = std::get_if<BoxObstacle>(&obstacle)) {
    const double c = std::cos(box->angle_rad), s = std::sin(box->angle_rad);
    std::vector<Vec2> corners;
    for (const auto& corner : {Vec2(-1, -1), Vec2(1, -1), Vec2(1, 1), Vec2(-1, 1)}) {
      const Vec2 local(corner.x() * box->half_extents_m.x(), corner.y() * box->half_extents_m.y());
      corners.push_back(box->center_m + Vec2(c * local.x() - s * local.y(), s * local.x() + c * local.y()));
    }
    return segmentMeetsConvexPolygon(corners, a_m, b_m);
  }
  return segmentMeetsConvexPolygon(std::get<PolygonObstacle>(obstacle).vertices_m, a_m, b_m);
}

bool segmentMeetsAnyObstacle(const WorldDescription& description, const Vec2& a_m, const Vec2& b_m) {
  return std::any_of(description.obstacles.begin(), description.obstacles.end(),
                     [&](const Obstacle& o) { return segmentMeetsObstacle(o, a_m, b_m); });
}

double obstacleArea(const Obstacle& obstacle) {
  if (const auto* circle = std::get_if<CircleObstacle>(&obstacle))
    return std::numbers::pi * circle->radius_m * circle->radius_m;
  if (const auto* box = std::get_if<BoxObstacle>(&obstacle))
    return 4.0 * box->half_extents_m.x() * box->half_extents_m.y();
  return std::abs(signedPolygonArea(std::get<PolygonObstacle>(obstacle).vertices_m));
}

double freeArea(const WorldDescription& description) {
  double area_m2 = description.arena.width_m * description.arena.height_m;
  for (const Obstacle& obstacle : description.obstacles) area_m2 -= obstacleArea(obstacle);
  return area_m2;
}

}  // namespace swarm::engine

#include "box2d_common.hpp"

#include <algorithm>

namespace swarm::engine::detail {

b2Body* buildStaticBodies(b2World& world, const WorldDescription& description, double scale, const Vec2& centre_m) {
  b2BodyDef def;  // static by default
  b2Body* statics = world.CreateBody(&def);
  const auto toInternal = [&](const Vec2& p_m) { return toInternalPoint(p_m, centre_m, scale); };
  const auto toInternalLength = [&](const Vec2& v) {
    return b2Vec2(static_cast<float>(v.x() * scale), static_cast<float>(v.y() * scale));
  };

  // Walls: boxes outside the arena, overlapping at the corners, so a robot pushed hard into a wall
  // is pushed back out rather than through a thin edge. They are a few robot diameters thick (and
  // more than Box2D's 2-unit maximum translation per step), not arena-sized: huge static boxes
  // bloat the broad-phase tree's upper nodes so that every query descends into them, which made a
  // Box2D step 17x slower at 100,000 robots (docs/performance.md).
  const float ax = static_cast<float>(0.5 * description.arena.width_m * scale);
  const float ay = static_cast<float>(0.5 * description.arena.height_m * scale);
  double largest_radius_m = 0.0;
  for (const RobotBody& body : description.robots) largest_radius_m = std::max(largest_radius_m, body.radius_m);
  const float t = static_cast<float>(std::max(4.0 * b2_maxTranslation, 8.0 * largest_radius_m * scale));
  const struct {
    b2Vec2 centre, half;
  } walls[] = {{{-ax - 0.5f * t, 0.0f}, {0.5f * t, ay + t}},
               {{ax + 0.5f * t, 0.0f}, {0.5f * t, ay + t}},
               {{0.0f, -ay - 0.5f * t}, {ax + t, 0.5f * t}},
               {{0.0f, ay + 0.5f * t}, {ax + t, 0.5f * t}}};
  for (const auto& wall : walls) {
    b2PolygonShape box;
    box.SetAsBox(wall.half.x, wall.half.y, wall.centre, 0.0f);
    statics->CreateFixture(&box, 0.0f);
  }

  for (const Obstacle& obstacle : description.obstacles) {
    if (const auto* circle = std::get_if<CircleObstacle>(&obstacle)) {
      b2CircleShape shape;
      shape.m_p = toInternal(circle->center_m);
      shape.m_radius = static_cast<float>(circle->radius_m * scale);
      statics->CreateFixture(&shape, 0.0f);
    } else if (const auto* box = std::get_if<BoxObstacle>(&obstacle)) {
      b2PolygonShape shape;
      const b2Vec2 half = toInternalLength(box->half_extents_m);
      shape.SetAsBox(half.x, half.y, toInternal(box->center_m),
                     static_cast<float>(box->angle_rad));
      statics->CreateFixture(&shape, 0.0f);
    } else {
      const auto& vertices_m = std::get<PolygonObstacle>(obstacle).vertices_m;
      b2Vec2 points[b2_maxPolygonVertices];
      for (std::size_t k = 0; k < vertices_m.size(); ++k) points[k] = toInternal(vertices_m[k]);
      b2PolygonShape shape;  // validated convex with edges >= 1% of the median radius
      shape.Set(points, static_cast<int32>(vertices_m.size()));
      statics->CreateFixture(&shape, 0.0f);
    }
  }
  return statics;
}

// A pass over every contact with its world manifold: once a control period, not once a substep
// (it was ~3% of a period at N = 1,024 when done after every step).
ContactStats gatherContacts(b2World& world, double scale) {
  const double inv_scale = 1.0 / scale;
  // Separations are negative when shapes overlap; for polygons they include the 0.01-unit skin.
  int touching = 0;
  float max_penetration = 0.0f;
  for (b2Contact* c = world.GetContactList(); c != nullptr; c = c->GetNext()) {
    if (!c->IsTouching()) continue;
    ++touching;
    b2WorldManifold manifold;
    c->GetWorldManifold(&manifold);
    for (int32 k = 0; k < c->GetManifold()->pointCount; ++k)
      max_penetration = std::max(max_penetration, -manifold.separations[k]);
  }
  ContactStats contacts;
  contacts.touching_pairs = touching;
  contacts.max_penetration_m = max_penetration * inv_scale;
  return contacts;
}

}  // namespace swarm::engine::detail

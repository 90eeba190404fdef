#include "box2d_bodies.hpp"

#include "internal.hpp"

#include <algorithm>

namespace swarm::engine::detail {

InternalFrame::InternalFrame(const WorldDescription& d)
    : scale(internalScale(d)), centre_m(0.5 * d.arena.width_m, 0.5 * d.arena.height_m) {}

b2Body* buildStatics(b2World& world, const WorldDescription& description, const InternalFrame& frame, int wall_pieces) {
  const double scale = frame.scale;
  b2BodyDef def;  // static by default
  b2Body* statics = world.CreateBody(&def);

  // Walls: boxes outside the arena, overlapping at the corners, so a robot pushed hard into a wall
  // is pushed back out rather than through a thin edge. They are a few robot diameters thick (and
  // more than Box2D's 2-unit maximum translation per step), not arena-sized: huge static boxes
  // bloat the broad-phase tree's upper nodes so that every query descends into them, which made a
  // Box2D step 17x slower at 100,000 robots (docs/performance.md). Cut into pieces, they make a
  // tighter tree still (buildStatics' wall_pieces).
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
    const bool along_x = wall.half.x > wall.half.y;
    const float piece = (along_x ? wall.half.x : wall.half.y) / static_cast<float>(wall_pieces);  // half length
    for (int p = 0; p < wall_pieces; ++p) {
      b2Vec2 half = wall.half, centre = wall.centre;
      const float offset = static_cast<float>(2 * p + 1 - wall_pieces) * piece;
      (along_x ? half.x : half.y) = piece;
      (along_x ? centre.x : centre.y) += offset;
      b2PolygonShape box;
      box.SetAsBox(half.x, half.y, centre, 0.0f);
      statics->CreateFixture(&box, 0.0f);
    }
  }

  for (const Obstacle& obstacle : description.obstacles) {
    if (const auto* circle = std::get_if<CircleObstacle>(&obstacle)) {
      b2CircleShape shape;
      shape.m_p = frame.toInternal(circle->center_m);
      shape.m_radius = static_cast<float>(circle->radius_m * scale);
      statics->CreateFixture(&shape, 0.0f);
    } else if (const auto* box = std::get_if<BoxObstacle>(&obstacle)) {
      b2PolygonShape shape;
      const b2Vec2 half = frame.toInternalLength(box->half_extents_m);
      shape.SetAsBox(half.x, half.y, frame.toInternal(box->center_m), static_cast<float>(box->angle_rad));
      statics->CreateFixture(&shape, 0.0f);
    } else {
      const auto& vertices_m = std::get<PolygonObstacle>(obstacle).vertices_m;
      b2Vec2 points[b2_maxPolygonVertices];
      for (std::size_t k = 0; k < vertices_m.size(); ++k) points[k] = frame.toInternal(vertices_m[k]);
      b2PolygonShape shape;  // validated convex with edges >= 1% of the median radius
      shape.Set(points, static_cast<int32>(vertices_m.size()));
      statics->CreateFixture(&shape, 0.0f);
    }
  }
  return statics;
}

namespace {

b2Body* createDisc(b2World& world, const RobotBody& body, const b2BodyDef& def, const InternalFrame& frame) {
  b2Body* b = world.CreateBody(&def);

  b2CircleShape disc;
  disc.m_radius = static_cast<float>(body.radius_m * frame.scale);
  b2FixtureDef fixture;
  fixture.shape = &disc;
  fixture.density = 0.0f;  // mass is set exactly below
  fixture.friction = static_cast<float>(body.friction);
  fixture.restitution = static_cast<float>(body.restitution);
  b->CreateFixture(&fixture);
  setRobotMass(b, body, frame);
  return b;
}

}  // namespace

b2Body* createRobotBody(b2World& world, const RobotBody& body, const b2Vec2& position, const InternalFrame& frame,
                        b2BodyType type, std::uintptr_t user) {
  b2BodyDef def;
  def.type = type;
  def.position = position;
  def.fixedRotation = true;
  def.allowSleep = false;
  def.linearDamping = 0.0f;
  def.userData.pointer = user;
  return createDisc(world, body, def, frame);
}

b2Body* createRotatingRobotBody(b2World& world, const RobotBody& body, const b2Vec2& position, float heading_rad,
                                const InternalFrame& frame) {
  b2BodyDef def;
  def.type = b2_dynamicBody;
  def.position = position;
  def.angle = heading_rad;
  def.fixedRotation = false;
  def.allowSleep = false;
  return createDisc(world, body, def, frame);
}

void setRobotMass(b2Body* b, const RobotBody& body, const InternalFrame& frame, double mass_factor) {
  const float radius = static_cast<float>(body.radius_m * frame.scale);
  b2MassData mass;
  mass.mass = static_cast<float>(body.mass_kg * mass_factor);
  mass.center.SetZero();
  mass.I = 0.5f * mass.mass * radius * radius;  // uniform disc (only rotating bodies use it)
  b->SetMassData(&mass);  // ignored by Box2D for static and kinematic bodies
}

float contactPenetration(b2Contact& contact) {
  // Separations are negative when shapes overlap; for polygons they include the 0.01-unit skin.
  b2WorldManifold manifold;
  contact.GetWorldManifold(&manifold);
  float deepest = 0.0f;
  for (int32 k = 0; k < contact.GetManifold()->pointCount; ++k) deepest = std::max(deepest, -manifold.separations[k]);
  return deepest;
}

void copyBodiesOut(const std::vector<b2Body*>& bodies, const InternalFrame& frame, PointArray& positions_m,
                   PointArray& velocities_m_per_s) {
  const double inv_scale = 1.0 / frame.scale;
  const Vec2& centre_m = frame.centre_m;
  for (std::size_t i = 0; i < bodies.size(); ++i) {
    const b2Vec2& p = bodies[i]->GetPosition();
    const b2Vec2& v = bodies[i]->GetLinearVelocity();
    positions_m(i, 0) = centre_m.x() + p.x * inv_scale;
    positions_m(i, 1) = centre_m.y() + p.y * inv_scale;
    velocities_m_per_s(i, 0) = v.x * inv_scale;
    velocities_m_per_s(i, 1) = v.y * inv_scale;
  }
}

// A pass over every contact with its world manifold: once a control period, not once a substep
// (it was ~3% of a period at N = 1,024 when done after every step).
ContactStats gatherContacts(b2World& world, const InternalFrame& frame) {
  int touching = 0;
  float max_penetration = 0.0f;
  for (b2Contact* c = world.GetContactList(); c != nullptr; c = c->GetNext()) {
    if (!c->IsTouching()) continue;
    ++touching;
    max_penetration = std::max(max_penetration, contactPenetration(*c));
  }
  ContactStats contacts;
  contacts.touching_pairs = touching;
  contacts.max_penetration_m = max_penetration * (1.0 / frame.scale);
  return contacts;
}

}  // namespace swarm::engine::detail

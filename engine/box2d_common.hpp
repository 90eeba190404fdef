// Private to swarm_engine: the Box2D pieces every Box2D world of the engine shares (World's
// holonomic discs, DiffDriveWorld's wheeled ones): the walls and obstacles, and the contact pass.
#pragma once

#include <swarm/engine/world.hpp>

#include <box2d/box2d.h>

namespace swarm::engine::detail {

// Internal frame: Box2D units, origin at the arena centre, internal = (metres - centre) * scale.
inline b2Vec2 toInternalPoint(const Vec2& p_m, const Vec2& centre_m, double scale) {
  const Vec2 q = (p_m - centre_m) * scale;
  return b2Vec2(static_cast<float>(q.x()), static_cast<float>(q.y()));
}

// One static body holding the four walls and every obstacle.
b2Body* buildStaticBodies(b2World& world, const WorldDescription& description, double scale, const Vec2& centre_m);

// Touching contacts and the deepest overlap (m) over every contact's world manifold.
ContactStats gatherContacts(b2World& world, double scale);

}  // namespace swarm::engine::detail

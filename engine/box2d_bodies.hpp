// Private Box2D helpers shared by World and PartitionedWorld (not installed): the internal frame,
// the static geometry, robot bodies and the contact pass, so both build exactly the same bodies.
#pragma once

#include <swarm/engine/world.hpp>
#include <swarm/engine/world_description.hpp>

#include <box2d/box2d.h>

#include <cstdint>
#include <vector>

namespace swarm::engine::detail {

// Internal frame: Box2D units, origin at the arena centre (float precision is symmetric there),
// internal = (metres - centre) * scale. Mass and time are unchanged, so forces scale like lengths.
struct InternalFrame {
  explicit InternalFrame(const WorldDescription& d);

  b2Vec2 toInternal(const Vec2& p_m) const {
    const Vec2 q = (p_m - centre_m) * scale;
    return b2Vec2(static_cast<float>(q.x()), static_cast<float>(q.y()));
  }
  b2Vec2 toInternalLength(const Vec2& v) const {
    return b2Vec2(static_cast<float>(v.x() * scale), static_cast<float>(v.y() * scale));
  }

  double scale;  // Box2D units per metre
  Vec2 centre_m;
};

// Walls and obstacles as fixtures of one static body of `world`, each wall cut into wall_pieces
// boxes along its length (1: one box a wall, as the single World has always had).
b2Body* buildStatics(b2World& world, const WorldDescription& description, const InternalFrame& frame,
                     int wall_pieces = 1);

// A robot body: fixed rotation, never sleeping, no damping, one disc fixture, its exact mass.
// type: b2_dynamicBody for robots; the partitioned world also makes kinematic or static copies.
// user: stored in the body's user data (0 = none).
b2Body* createRobotBody(b2World& world, const RobotBody& body, const b2Vec2& position, const InternalFrame& frame,
                        b2BodyType type = b2_dynamicBody, std::uintptr_t user = 0);

// A robot body that turns (a diff-drive disc): as createRobotBody, with rotation and an initial heading.
b2Body* createRotatingRobotBody(b2World& world, const RobotBody& body, const b2Vec2& position, float heading_rad,
                                const InternalFrame& frame);

// Sets the robot's exact mass times mass_factor (fixture density is 0; SetType to dynamic resets
// the mass to 1). Keeps the body's contacts.
void setRobotMass(b2Body* b, const RobotBody& body, const InternalFrame& frame, double mass_factor = 1.0);

// The deepest overlap over a touching contact's manifold points, in Box2D units (>= 0).
float contactPenetration(b2Contact& contact);

// Positions (m, world frame) and velocities (m/s) of bodies, one row each.
void copyBodiesOut(const std::vector<b2Body*>& bodies, const InternalFrame& frame, PointArray& positions_m,
                   PointArray& velocities_m_per_s);

// Touching contacts of `world` and the deepest overlap among them, in metres.
ContactStats gatherContacts(b2World& world, const InternalFrame& frame);

}  // namespace swarm::engine::detail

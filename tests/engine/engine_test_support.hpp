// Shared fixtures for the engine tests: descriptions and a world driven by the PD tracker.
#pragma once

#include <swarm/control/pd_tracker.hpp>
#include <swarm/engine/placement.hpp>
#include <swarm/engine/world.hpp>

#include <algorithm>
#include <limits>
#include <utility>
#include <vector>

namespace swarm::engine::testing {

inline WorldDescription sameRobots(int count, double radius_m, double mass_kg, Arena arena = {}) {
  WorldDescription d;
  d.arena = arena;
  RobotBody body;
  body.radius_m = radius_m;
  body.mass_kg = mass_kg;
  d.robots.assign(count, body);
  return d;
}

// A world (World, PartitionedWorld) whose robots follow velocity targets through the PD tracker,
// one substep at a time (the tracker runs at the substep rate, as in the real loop). Arguments
// after max_accel go to the world's constructor after the seed.
template <class WorldT>
class Tracked {
 public:
  template <class... Extra>
  Tracked(const WorldDescription& d, const PointArray& positions_m, std::uint64_t seed, control::PdGains gains,
          double max_accel_m_per_s2, Extra&&... extra)
      : world(d, positions_m, seed, std::forward<Extra>(extra)...), gains_(gains) {
    const int n = world.robotCount();
    mass_kg_.resize(n);
    max_force_N_.resize(n);
    for (int i = 0; i < n; ++i) {
      mass_kg_[i] = d.robots[i].mass_kg;
      max_force_N_[i] = mass_kg_[i] * max_accel_m_per_s2;
    }
    forces_N_.setZero(n, 2);
    state_.reset(n);
  }

  void substep(const PointArray& v_ref_m_per_s, double h_s) {
    control::computeTrackerForces(gains_, mass_kg_, max_force_N_, v_ref_m_per_s,
                                  world.velocities(), h_s, state_, forces_N_);
    world.step(forces_N_, h_s, 1);
  }

  WorldT world;

 private:
  control::PdGains gains_;
  ScalarArray mass_kg_;
  ScalarArray max_force_N_;
  control::PdTrackerState state_;
  PointArray forces_N_;
};

class TrackedWorld : public Tracked<World> {
 public:
  TrackedWorld(const WorldDescription& d, const PointArray& positions_m, std::uint64_t seed, control::PdGains gains,
               double max_accel_m_per_s2 = std::numeric_limits<double>::infinity())
      : Tracked<World>(d, positions_m, seed, gains, max_accel_m_per_s2) {}
};

// Velocity targets toward a point, at most max_speed, slowing linearly within slow_radius_m.
inline void velocitiesToward(const PointArray& positions_m, const Vec2& goal_m,
                             double max_speed_m_per_s, double slow_radius_m, PointArray& v_out) {
  for (Eigen::Index i = 0; i < positions_m.rows(); ++i) {
    const Vec2 offset = goal_m - positions_m.row(i).transpose();
    const double distance = offset.norm();
    const double speed = max_speed_m_per_s * std::min(1.0, distance / slow_radius_m);
    const Vec2 v = distance > 0.0 ? Vec2(offset * (speed / distance)) : Vec2::Zero();
    v_out.row(i) = v.transpose();
  }
}

}  // namespace swarm::engine::testing

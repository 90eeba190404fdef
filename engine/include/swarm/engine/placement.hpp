// Initial robot placement without overlaps.
#pragma once

#include <swarm/common/rng.hpp>
#include <swarm/engine/world_description.hpp>

#include <functional>

namespace swarm::engine {

// Unnormalised density over the arena, >= 0 (m^-2). Empty means uniform over the free area.
using PlacementDensity = std::function<double(const Vec2& point_m)>;

// Samples one position per robot in description.robots from the density (rejection sampling),
// rejecting overlaps with robots already placed, walls and obstacles. Throws InputError when
// placement cannot succeed within a bounded number of attempts, saying how many were placed.
PointArray sampleRobotPositions(const WorldDescription& description, const PlacementDensity& density,
                                Rng& rng);

// Checks given positions: inside the arena, clear of obstacles and of each other.
// Throws InputError naming the first offending robot.
void checkRobotPositions(const WorldDescription& description, const PointArray& positions_m);

}  // namespace swarm::engine

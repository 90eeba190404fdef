// Packing feasibility of a target density for disc robots of finite size.
// A density p_star (mass 1, m^-2) asks for N p_star(x) robots per m^2; with discs of mean area
// a = mean(pi r_i^2) the covered area fraction at the peak is p*_max N a. Discs cannot cover more
// than the hexagonal packing fraction pi / (2 sqrt 3) = 0.9069, so a target above it cannot be
// reached and the swarm jams at the limit instead.
#pragma once

#include <swarm/common/types.hpp>
#include <swarm/control/grid.hpp>
#include <swarm/control/target.hpp>

#include <string>

namespace swarm::control {

inline constexpr double kHexagonalPackingFraction = 0.9069;  // pi / (2 sqrt 3), densest disc packing

struct PackingCheck {
  double peak_density_per_m2 = 0.0;     // p*_max
  double required_area_fraction = 0.0;  // p*_max * total robot disc area
  double limit = kHexagonalPackingFraction;
  double cap_density_per_m2 = 0.0;      // largest feasible density, limit / total disc area
  bool feasible = true;                 // required_area_fraction <= limit
};

// total_disc_area_m2 = sum over robots of pi r_i^2 (= N pi r^2 for equal robots).
PackingCheck checkPacking(const GridField& p_star, double total_disc_area_m2,
                          double limit = kHexagonalPackingFraction);

// "target peak p*_max = ... 1/m^2 needs area fraction ... > packing limit 0.9069 ..." (for warnings).
std::string describeInfeasibility(const PackingCheck& check);

// Caps a mass-1 density at cap_per_m2 by water-filling: q = min(cap, p + lambda) on free cells,
// with the one lambda >= 0 that restores mass 1 (found exactly: the capped set only grows).
// This q is the L2-closest density to p that respects the cap, so it moves as little mass as
// possible, and it moves it to the cells that have room, evenly. Masked cells (mask nonzero,
// optional, ny x nx) keep their value. Works in place and allocates nothing (usable per tick).
// Throws InputError if even cap everywhere cannot hold mass 1.
void capDensityInPlace(const Grid& grid, GridField& density, double cap_per_m2,
                       const CellMask* obstacle_mask = nullptr);

}  // namespace swarm::control

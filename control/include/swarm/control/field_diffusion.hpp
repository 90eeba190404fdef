// Localisation-free stochastic density control: Li, Feng, Ehrhard, Shen, Cobos, Zhang, Elamvazhuthi,
// Berman, Haberland & Bertozzi, "Decentralized stochastic control of robotic swarm density: theory,
// simulation, and experiment", IROS 2017. A robot knows no position and talks to no one: it senses
// only the target's value p*(x) where it stands and random-walks with a diffusion coefficient set by
// that value, chosen so that the swarm's stationary density is p*.
//
// The coefficient. The walk is Ito: each period a robot steps by sqrt(2 D(X) dt) N(0, I) with D read
// at the point it starts from, so the density obeys dp/dt = Laplacian(D p) (not div(D grad p)), with
// no flux through reflecting walls: grad(D p) . n = 0. Its stationary solution has D p constant, so
//   p_inf  proportional to  1 / D,   and   D(x) = D_mean / (p*(x) A)
// makes p_inf = p* (A the arena area, D_mean the coefficient where p* equals its mean 1 / A). (With
// the Stratonovich or the Fick reading the stationary density would be ~ 1/sqrt(D) or uniform: the
// tests tell them apart.)
//
// Bounds. The target's floor sets the largest coefficient, D_max = D_mean / (p*_min A) (100 D_mean at
// target.hpp's default floor of 1%), and its peak the smallest. The walk approximates the equation
// only while a step is short against the scale on which p* varies (its grid cells, sensed bilinearly
// here): maxTimeStep_s(step) = step^2 / (2 D_max) keeps the largest step's standard deviation at
// `step`. A plant that diffuses by itself (sigma, ideal mode's noise) adds to the commanded walk, so
// the law commands D - sigma and needs D_min >= sigma.
#pragma once

#include <swarm/common/types.hpp>
#include <swarm/control/grid.hpp>

#include <limits>

namespace swarm::control {

struct FieldDiffusionParams {
  double diffusion_at_mean_m2_per_s = 0.002;  // D_mean, > 0
  double plant_diffusion_m2_per_s = 0.0;      // sigma the plant adds by itself, >= 0
  // D is never above this (> 0; inf: no cap). A velocity-limited robot cannot walk faster: where
  // D_mean / (p* A) exceeds it the stationary density is D_mean / (cap A), above p*.
  double max_diffusion_m2_per_s = std::numeric_limits<double>::infinity();
};

class FieldDiffusionLaw {
 public:
  // p_star (ny x nx, m^-2): finite and > 0 everywhere (target.hpp floors it); normalised here.
  // Throws InputError for a cell that is not, for parameters out of range, or when the smallest
  // coefficient D_min is below the plant's own diffusion (naming both); ContractError for a field of
  // the wrong shape.
  FieldDiffusionLaw(const Grid& grid, const GridField& p_star, FieldDiffusionParams params);

  const Grid& grid() const { return grid_; }
  const FieldDiffusionParams& params() const { return params_; }
  const GridField& target() const { return p_star_; }

  // The sensor: p* at (x, y), bilinear between cell centres (sampleBilinear). The one thing a robot
  // of this law may read about the world.
  double sense(double x_m, double y_m) const { return sampleBilinear(grid_, p_star_, x_m, y_m); }

  // D(p) = D_mean / (p A) for a sensed value p, clamped to [p*_min, p*_max] (a reading outside the
  // target's range, from noise or another map, cannot ask for more than D_max or less than D_min),
  // and at most max_diffusion_m2_per_s.
  double diffusionFor(double sensed_density_per_m2) const;
  double minDiffusion_m2_per_s() const { return d_min_; }
  double maxDiffusion_m2_per_s() const { return d_max_; }  // with the cap
  // The target density below which the cap binds (0 when it never does).
  double cappedBelow_per_m2() const { return capped_below_; }
  // The longest period for which the largest step's standard deviation is max_step_m.
  double maxTimeStep_s(double max_step_m) const { return max_step_m * max_step_m / (2.0 * d_max_); }

  // The velocity to hold for one period dt: sqrt(2 (D(p) - sigma) / dt) (normal_x, normal_y), the
  // normals standard and independent (the robot's own seeded stream), so that the period's
  // displacement is sqrt(2 (D - sigma) dt) N(0, I). Allocates nothing.
  Vec2 velocityCommand(double sensed_density_per_m2, double dt_s, double normal_x, double normal_y) const;

 private:
  Grid grid_;
  GridField p_star_;
  FieldDiffusionParams params_;
  double p_min_ = 0.0, p_max_ = 0.0, d_min_ = 0.0, d_max_ = 0.0, capped_below_ = 0.0;
};

}  // namespace swarm::control

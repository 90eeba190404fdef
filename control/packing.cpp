#include <swarm/control/packing.hpp>

#include <algorithm>
#include <cstdio>

namespace swarm::control {

PackingCheck checkPacking(const GridField& p_star, double total_disc_area_m2, double limit) {
  PackingCheck check;
  check.limit = limit;
  check.peak_density_per_m2 = p_star.maxCoeff();
  check.required_area_fraction = check.peak_density_per_m2 * total_disc_area_m2;
  check.cap_density_per_m2 = limit / total_disc_area_m2;
  check.feasible = check.required_area_fraction <= limit;
  return check;
}

std::string describeInfeasibility(const PackingCheck& check) {
  char text[320];
  std::snprintf(text, sizeof text,
                "infeasible target: its peak p*_max = %.4g 1/m^2 asks for robot area fraction %.3f there, above "
                "the hexagonal packing limit %.4f (cap %.4g 1/m^2); the swarm will jam at the peak "
                "(--feasible-target caps the target at the limit)",
                check.peak_density_per_m2, check.required_area_fraction, check.limit, check.cap_density_per_m2);
  return text;
}

void capDensityInPlace(const Grid& grid, GridField& density, double cap_per_m2, const CellMask* obstacle_mask) {
  const double cell_area = grid.cellArea();
  const bool masked = obstacle_mask != nullptr && obstacle_mask->size() == density.size();
  auto isFree = [&](Eigen::Index k) { return !masked || obstacle_mask->data()[k] == 0; };
  const Eigen::Index cells = density.size();
  double* p = density.data();

  double fixed_mass = 0.0;  // masked cells, untouched
  Eigen::Index free_cells = 0;
  for (Eigen::Index k = 0; k < cells; ++k) {
    if (isFree(k)) ++free_cells;
    else fixed_mass += p[k] * cell_area;
  }
  const double free_mass = 1.0 - fixed_mass;  // what the free cells must hold
  if (cap_per_m2 * static_cast<double>(free_cells) * cell_area < free_mass)
    throw InputError("cannot cap the target at " + std::to_string(cap_per_m2) +
                     " 1/m^2: even that density everywhere holds less than mass 1 (too many or too large robots "
                     "for the arena)");
  if (p == nullptr || density.maxCoeff() <= cap_per_m2) return;

  // lambda for a given capped set {p + lambda >= cap}: the uncapped cells share the rest evenly.
  // Each pass can only add cells to the capped set (lambda grows), so this ends in <= cells passes.
  double lambda = 0.0;
  for (Eigen::Index pass = 0; pass <= cells; ++pass) {
    Eigen::Index capped = 0, open = 0;
    double open_mass = 0.0;
    for (Eigen::Index k = 0; k < cells; ++k) {
      if (!isFree(k)) continue;
      if (p[k] + lambda >= cap_per_m2) ++capped;
      else {
        ++open;
        open_mass += p[k] * cell_area;
      }
    }
    const double next = open == 0 ? 0.0
        : (free_mass - static_cast<double>(capped) * cap_per_m2 * cell_area - open_mass) /
              (static_cast<double>(open) * cell_area);
    if (open == 0 || next <= lambda) {
      lambda = std::max(lambda, next);
      break;
    }
    lambda = next;
  }
  for (Eigen::Index k = 0; k < cells; ++k)
    if (isFree(k)) p[k] = std::min(cap_per_m2, p[k] + lambda);
  // Renormalise the rounding away; a scale below 1 + 1e-12 keeps the cap within rounding.
  const double mass = integrate(grid, density);
  if (mass > 0.0) density /= mass;
}

}  // namespace swarm::control

#include <swarm/control/field_diffusion.hpp>

#include <algorithm>
#include <cmath>
#include <string>

namespace swarm::control {

FieldDiffusionLaw::FieldDiffusionLaw(const Grid& grid, const GridField& p_star, FieldDiffusionParams params)
    : grid_(grid), p_star_(p_star), params_(params) {
  validateGrid(grid);
  if (p_star.rows() != grid.ny || p_star.cols() != grid.nx)
    throw ContractError("FieldDiffusionLaw: target is " + std::to_string(p_star.rows()) + " x " +
                        std::to_string(p_star.cols()) + ", grid is " + std::to_string(grid.ny) + " x " +
                        std::to_string(grid.nx));
  if (!std::isfinite(params.diffusion_at_mean_m2_per_s) || !(params.diffusion_at_mean_m2_per_s > 0.0))
    throw InputError("field-diffusion: diffusion_at_mean_m2_per_s = " +
                     std::to_string(params.diffusion_at_mean_m2_per_s) + ": must be finite and > 0");
  if (!std::isfinite(params.plant_diffusion_m2_per_s) || params.plant_diffusion_m2_per_s < 0.0)
    throw InputError("field-diffusion: plant_diffusion_m2_per_s = " + std::to_string(params.plant_diffusion_m2_per_s) +
                     ": must be finite and >= 0");
  for (int iy = 0; iy < grid.ny; ++iy)
    for (int ix = 0; ix < grid.nx; ++ix)
      if (!std::isfinite(p_star(iy, ix)) || !(p_star(iy, ix) > 0.0))
        throw InputError("field-diffusion: target cell (row " + std::to_string(iy) + ", column " + std::to_string(ix) +
                         ") is " + std::to_string(p_star(iy, ix)) +
                         "; D = D_mean / (p* A) needs p* > 0 everywhere (floor the target)");
  if (!(params.max_diffusion_m2_per_s > 0.0))
    throw InputError("field-diffusion: max_diffusion_m2_per_s = " + std::to_string(params.max_diffusion_m2_per_s) +
                     ": must be > 0 (inf: no cap)");
  p_star_ /= integrate(grid, p_star_);
  p_min_ = p_star_.minCoeff();
  p_max_ = p_star_.maxCoeff();
  const double area = grid.width_m * grid.height_m;
  d_max_ = std::min(params.diffusion_at_mean_m2_per_s / (p_min_ * area), params.max_diffusion_m2_per_s);
  d_min_ = params.diffusion_at_mean_m2_per_s / (p_max_ * area);
  if (d_min_ > params.max_diffusion_m2_per_s)
    throw InputError("field-diffusion: max_diffusion_m2_per_s = " + std::to_string(params.max_diffusion_m2_per_s) +
                     " m^2/s is below the smallest coefficient D_min = " + std::to_string(d_min_) +
                     " m^2/s: every robot would walk alike and the density would be uniform");
  if (params.diffusion_at_mean_m2_per_s / (p_min_ * area) > params.max_diffusion_m2_per_s)
    capped_below_ = params.diffusion_at_mean_m2_per_s / (params.max_diffusion_m2_per_s * area);
  if (d_min_ < params.plant_diffusion_m2_per_s)
    throw InputError("field-diffusion: the smallest coefficient D_min = " + std::to_string(d_min_) +
                     " m^2/s (at the target's peak) is below the plant's own diffusion " +
                     std::to_string(params.plant_diffusion_m2_per_s) +
                     " m^2/s; raise diffusion_at_mean_m2_per_s to at least " +
                     std::to_string(params.plant_diffusion_m2_per_s * p_max_ * area));
}

double FieldDiffusionLaw::diffusionFor(double sensed_density_per_m2) const {
  const double p = std::clamp(sensed_density_per_m2, p_min_, p_max_);  // NaN: p_min_ (largest D, bounded)
  const double area = grid_.width_m * grid_.height_m;
  return std::min(params_.diffusion_at_mean_m2_per_s / ((std::isnan(p) ? p_min_ : p) * area),
                  params_.max_diffusion_m2_per_s);
}

Vec2 FieldDiffusionLaw::velocityCommand(double sensed_density_per_m2, double dt_s, double normal_x,
                                        double normal_y) const {
  if (!(dt_s > 0.0)) throw ContractError("FieldDiffusionLaw::velocityCommand: dt " + std::to_string(dt_s));
  const double commanded = std::max(0.0, diffusionFor(sensed_density_per_m2) - params_.plant_diffusion_m2_per_s);
  const double speed = std::sqrt(2.0 * commanded / dt_s);
  return Vec2(speed * normal_x, speed * normal_y);
}

}  // namespace swarm::control

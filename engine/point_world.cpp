#include "internal.hpp"

#include <swarm/engine/world.hpp>

#include <cmath>
#include <string>

namespace swarm::engine {
namespace {

using detail::formatNumber;

// Folds a coordinate into [0, length] as a mirror would: the path is unfolded with period
// 2 * length, so a jump of any size (several arena widths) still lands inside.
double reflectInto(double x, double length) {
  const double period = 2.0 * length;
  double y = std::fmod(x, period);
  if (y < 0.0) y += period;
  return y > length ? period - y : y;
}

}  // namespace

PointWorld::PointWorld(const Arena& arena, const PointArray& initial_positions_m,
                       double sigma_m2_per_s, std::uint64_t noise_seed)
    : arena_(arena),
      sigma_m2_per_s_(sigma_m2_per_s),
      rng_(noise_seed),
      positions_(initial_positions_m),
      velocities_(PointArray::Zero(initial_positions_m.rows(), 2)) {
  if (!std::isfinite(arena.width_m) || arena.width_m <= 0.0)
    throw InputError("arena.width_m = " + formatNumber(arena.width_m) +
                     " m: must be finite and > 0");
  if (!std::isfinite(arena.height_m) || arena.height_m <= 0.0)
    throw InputError("arena.height_m = " + formatNumber(arena.height_m) +
                     " m: must be finite and > 0");
  if (!std::isfinite(sigma_m2_per_s) || sigma_m2_per_s < 0.0)
    throw InputError("sigma_m2_per_s = " + formatNumber(sigma_m2_per_s) +
                     " m^2/s: must be finite and >= 0");
  for (Eigen::Index i = 0; i < positions_.rows(); ++i) {
    const double x = positions_(i, 0);
    const double y = positions_(i, 1);
    if (!(x >= 0.0 && x <= arena.width_m && y >= 0.0 && y <= arena.height_m))
      throw InputError("robot " + std::to_string(i) + " at " +
                       detail::formatPoint(positions_.row(i).transpose()) +
                       " m: must lie inside the arena [0, " + formatNumber(arena.width_m) +
                       "] x [0, " + formatNumber(arena.height_m) + "] m");
  }
}

void PointWorld::step(const PointArray& velocities_m_per_s, double dt_s) {
  if (velocities_m_per_s.rows() != positions_.rows())
    throw InputError("PointWorld::step velocities: " + std::to_string(velocities_m_per_s.rows()) +
                     " rows, need " + std::to_string(positions_.rows()));
  if (!std::isfinite(dt_s) || dt_s <= 0.0)
    throw InputError("PointWorld::step dt_s = " + formatNumber(dt_s) +
                     " s: must be finite and > 0");
  const double noise_m = std::sqrt(2.0 * sigma_m2_per_s_ * dt_s);
  velocities_ = velocities_m_per_s;  // same shape: Eigen copies without reallocating
  for (Eigen::Index i = 0; i < positions_.rows(); ++i) {
    const double x = positions_(i, 0) + velocities_(i, 0) * dt_s + noise_m * rng_.normal();
    const double y = positions_(i, 1) + velocities_(i, 1) * dt_s + noise_m * rng_.normal();
    positions_(i, 0) = reflectInto(x, arena_.width_m);
    positions_(i, 1) = reflectInto(y, arena_.height_m);
  }
}

}  // namespace swarm::engine

#include <swarm/control/target_region.hpp>

#include <swarm/common/parallel.hpp>

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>

namespace swarm::control {
namespace {

constexpr long long kPointsPerChunk = 65536;
constexpr int kMaxChunks = 32;
constexpr double kTieTolerance = 1e-9;  // relative: plateau cells differ by rounding only

}  // namespace

TargetRegion::TargetRegion(const Grid& grid, double mass_fraction, int max_points)
    : grid_(grid), mass_fraction_(mass_fraction), max_points_(max_points) {
  if (!(mass_fraction > 0.0 && mass_fraction <= 1.0))
    throw ContractError("TargetRegion: mass fraction " + std::to_string(mass_fraction) + " is not in (0, 1]");
  validateGrid(grid);
  cells_ = CellMask::Zero(grid.ny, grid.nx);
  sorted_.resize(static_cast<std::size_t>(grid.nx) * static_cast<std::size_t>(grid.ny));
  chunk_counts_.assign(static_cast<std::size_t>(chunkCount(max_points, kPointsPerChunk, kMaxChunks)), 0);
}

void TargetRegion::setTarget(const GridField& p_star) {
  if (p_star.rows() != grid_.ny || p_star.cols() != grid_.nx)
    throw ContractError("TargetRegion::setTarget: the target is not on the grid");
  std::copy(p_star.data(), p_star.data() + p_star.size(), sorted_.begin());
  std::sort(sorted_.begin(), sorted_.end(), std::greater<>());
  const double total = p_star.sum();
  // The largest threshold whose superlevel set holds the fraction: walk down the sorted values.
  double cumulative = 0.0;
  threshold_per_m2_ = sorted_.back();
  for (const double v : sorted_) {
    cumulative += v;
    if (cumulative >= mass_fraction_ * total * (1.0 - 1e-12)) {
      threshold_per_m2_ = v;
      break;
    }
  }
  const double cut = threshold_per_m2_ * (1.0 - kTieTolerance);
  double inside = 0.0;
  Eigen::Index count = 0;
  for (int iy = 0; iy < grid_.ny; ++iy)
    for (int ix = 0; ix < grid_.nx; ++ix) {
      const bool in = p_star(iy, ix) >= cut;
      cells_(iy, ix) = in ? 1 : 0;
      if (in) inside += p_star(iy, ix), ++count;
    }
  target_mass_ = total > 0.0 ? inside / total : 0.0;
  area_fraction_ = static_cast<double>(count) / static_cast<double>(p_star.size());
}

double TargetRegion::pointFraction(const PointArray& points_m) {
  const Eigen::Index n = points_m.rows();
  if (n > max_points_) throw ContractError("TargetRegion::pointFraction: more points than max_points");
  if (n == 0) return 0.0;
  const int chunks = chunkCount(n, kPointsPerChunk, kMaxChunks);
  const double inv_dx = 1.0 / grid_.dx(), inv_dy = 1.0 / grid_.dy();
  const double last_x = grid_.nx - 1, last_y = grid_.ny - 1;
  const double* p = points_m.data();
  const unsigned char* cells = cells_.data();
  defaultThreadPool().run(chunks, [&](int chunk) {
    const Eigen::Index begin = n * chunk / chunks, end = n * (chunk + 1) / chunks;
    long long inside = 0;
    for (Eigen::Index i = begin; i < end; ++i) {
      // Clamped before the cast, truncation is the floor (std::floor is a call without SSE4.1).
      const int ix = static_cast<int>(std::clamp(p[2 * i] * inv_dx, 0.0, last_x));
      const int iy = static_cast<int>(std::clamp(p[2 * i + 1] * inv_dy, 0.0, last_y));
      inside += cells[static_cast<std::size_t>(iy) * static_cast<std::size_t>(grid_.nx) + static_cast<std::size_t>(ix)];
    }
    chunk_counts_[static_cast<std::size_t>(chunk)] = inside;
  });
  long long inside = 0;
  for (int chunk = 0; chunk < chunks; ++chunk) inside += chunk_counts_[static_cast<std::size_t>(chunk)];
  return static_cast<double>(inside) / static_cast<double>(n);
}

double TargetRegion::fractionOfSubcellCounts(const int* counts, int per_cell, Eigen::Index n) const {
  if (n == 0) return 0.0;
  const int sub_nx = grid_.nx * per_cell, sub_ny = grid_.ny * per_cell;
  long long inside = 0;
  for (int sy = 0; sy < sub_ny; ++sy) {
    const unsigned char* cells = cells_.data() + static_cast<std::size_t>(sy / per_cell) * static_cast<std::size_t>(grid_.nx);
    const int* row = counts + static_cast<std::size_t>(sy) * static_cast<std::size_t>(sub_nx);
    for (int ix = 0; ix < grid_.nx; ++ix)
      if (cells[ix] != 0)
        for (int q = 0; q < per_cell; ++q) inside += row[ix * per_cell + q];
  }
  return static_cast<double>(inside) / static_cast<double>(n);
}

}  // namespace swarm::control

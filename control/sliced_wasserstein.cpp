#include <swarm/control/sliced_wasserstein.hpp>

#include <swarm/common/parallel.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

namespace swarm::control {
namespace {

// Points per chunk of the counting pass: chunks depend on N alone (determinism rule), and the
// counts are integers, so their sum is the same in any order.
constexpr long long kPointsPerChunk = 32768;
constexpr int kMaxChunks = 32;

}  // namespace

SlicedWasserstein::SlicedWasserstein(const Grid& grid, int max_points, SlicedWassersteinOptions options)
    : grid_(grid), options_(options), max_points_(max_points) {
  if (options.directions < 2 || options.directions > 180)
    throw ContractError("SlicedWasserstein: directions = " + std::to_string(options.directions) + ", need 2..180");
  if (options.bins_per_cell < 1 || options.bins_per_cell > 64)
    throw ContractError("SlicedWasserstein: bins_per_cell = " + std::to_string(options.bins_per_cell) +
                        ", need 1..64");
  if (max_points < 1) throw ContractError("SlicedWasserstein: max_points must be >= 1");
  validateGrid(grid);
  bin_m_ = std::min(grid.dx(), grid.dy()) / options.bins_per_cell;
  const int k_count = options.directions;
  cos_.resize(static_cast<std::size_t>(k_count));
  sin_.resize(static_cast<std::size_t>(k_count));
  origin_m_.resize(static_cast<std::size_t>(k_count));
  bins_.resize(static_cast<std::size_t>(k_count));
  offset_.resize(static_cast<std::size_t>(k_count));
  directional_.assign(static_cast<std::size_t>(k_count), 0.0);
  for (int k = 0; k < k_count; ++k) {
    const double angle = directionAngle(k);
    const double c = std::cos(angle), s = std::sin(angle);  // s > 0: y projects onto [0, H s]
    const double lo = std::min(0.0, grid.width_m * c), hi = std::max(0.0, grid.width_m * c) + grid.height_m * s;
    const auto kk = static_cast<std::size_t>(k);
    cos_[kk] = c;
    sin_[kk] = s;
    origin_m_[kk] = lo;
    bins_[kk] = std::max(1, static_cast<int>(std::ceil((hi - lo) / bin_m_ - 1e-9)));
    offset_[kk] = total_bins_;
    total_bins_ += bins_[kk];
  }
  target_cdf_.assign(static_cast<std::size_t>(total_bins_ + k_count), 0.0);
  point_cdf_.assign(target_cdf_.size(), 0.0);
  spline_.assign(3 * static_cast<std::size_t>(total_bins_), 0.0);
  chunks_ = chunkCount(max_points, kPointsPerChunk, kMaxChunks);
  counts_.assign(static_cast<std::size_t>(chunks_) * static_cast<std::size_t>(total_bins_), 0);
}

double SlicedWasserstein::directionAngle(int k) const {
  return (k + 0.5) * std::numbers::pi / options_.directions;
}

void SlicedWasserstein::setTarget(const GridField& density) {
  if (density.rows() != grid_.ny || density.cols() != grid_.nx)
    throw ContractError("SlicedWasserstein::setTarget: density is " + std::to_string(density.rows()) + " x " +
                        std::to_string(density.cols()) + ", grid is " + std::to_string(grid_.ny) + " x " +
                        std::to_string(grid_.nx));
  double mass = 0.0;
  for (int iy = 0; iy < grid_.ny; ++iy)
    for (int ix = 0; ix < grid_.nx; ++ix) {
      const double v = density(iy, ix);
      if (!std::isfinite(v) || v < 0.0)
        throw InputError("sliced Wasserstein target: cell (row " + std::to_string(iy) + ", column " +
                         std::to_string(ix) + ") = " + std::to_string(v) + ": densities must be finite and >= 0");
      mass += v;
    }
  if (!(mass > 0.0)) throw InputError("sliced Wasserstein target: zero mass");
  const double dx = grid_.dx(), dy = grid_.dy();
  // Each cell is uniform over its rectangle; its projection is the sum of two uniform variables, a
  // trapezoid whose density is m / (A B) [(s-b0)+ - (s-b1)+ - (s-b2)+ + (s-b3)+] (A, B the widths).
  // The CDF at a node t is then the sum over breakpoints below t of sign c (t - b)^2 / 2, which
  // running sums of c, c b and c b^2 over the bins give exactly.
  for (int k = 0; k < options_.directions; ++k) {
    const auto kk = static_cast<std::size_t>(k);
    const double c = cos_[kk], s = sin_[kk], origin = origin_m_[kk];
    const int bins = bins_[kk];
    double* spline = spline_.data() + 3 * static_cast<std::size_t>(offset_[kk]);
    std::fill(spline, spline + 3 * static_cast<std::size_t>(bins), 0.0);
    const double width_x = dx * std::abs(c), width_y = dy * s;
    const double inv_area = 1.0 / (width_x * width_y);
    const auto deposit = [&](double b, double weight) {
      const int bin = std::max(0, static_cast<int>(std::floor(b / bin_m_)));
      if (bin >= bins) return;  // at or beyond the last node: adds nothing to any node
      double* cell = spline + 3 * static_cast<std::size_t>(bin);
      cell[0] += weight;
      cell[1] += weight * b;
      cell[2] += weight * b * b;
    };
    for (int iy = 0; iy < grid_.ny; ++iy)
      for (int ix = 0; ix < grid_.nx; ++ix) {
        const double m = density(iy, ix) / mass;
        if (m == 0.0) continue;
        const double x0 = ix * dx, y0 = iy * dy;
        const double start = std::min(x0 * c, (x0 + dx) * c) + y0 * s - origin;
        const double weight = m * inv_area;
        deposit(start, weight);
        deposit(start + width_x, -weight);
        deposit(start + width_y, -weight);
        deposit(start + width_x + width_y, weight);
      }
    double* cdf = target_cdf_.data() + offset_[kk] + k;
    double r0 = 0.0, r1 = 0.0, r2 = 0.0, previous = 0.0;
    cdf[0] = 0.0;
    for (int i = 1; i <= bins; ++i) {
      const double* cell = spline + 3 * static_cast<std::size_t>(i - 1);
      r0 += cell[0];
      r1 += cell[1];
      r2 += cell[2];
      const double t = i * bin_m_;
      // Rounding leaves ~1e-12 of noise: keep the CDF monotone and within [0, 1].
      previous = std::clamp(0.5 * (r0 * t * t - 2.0 * r1 * t + r2), previous, 1.0);
      cdf[i] = previous;
    }
    const double total = cdf[bins];
    for (int i = 1; i < bins; ++i) cdf[i] /= total;
    cdf[bins] = 1.0;
  }
}

double SlicedWasserstein::distance(const PointArray& points_m) {
  const Eigen::Index n = points_m.rows();
  if (n < 1 || n > max_points_)
    throw ContractError("SlicedWasserstein::distance: " + std::to_string(n) + " points, need 1.." +
                        std::to_string(max_points_));
  const int chunks = chunkCount(n, kPointsPerChunk, kMaxChunks);
  const int k_count = options_.directions;
  const double inv_bin = 1.0 / bin_m_, w = grid_.width_m, h = grid_.height_m;
  const double* p = points_m.data();
  defaultThreadPool().run(chunks, [&](int chunk) {
    int* counts = counts_.data() + static_cast<std::size_t>(chunk) * static_cast<std::size_t>(total_bins_);
    std::fill(counts, counts + total_bins_, 0);
    const Eigen::Index begin = n * chunk / chunks, end = n * (chunk + 1) / chunks;
    for (Eigen::Index i = begin; i < end; ++i) {
      const double x = std::clamp(p[2 * i], 0.0, w), y = std::clamp(p[2 * i + 1], 0.0, h);
      for (int k = 0; k < k_count; ++k) {
        const auto kk = static_cast<std::size_t>(k);
        const int bin = static_cast<int>((x * cos_[kk] + y * sin_[kk] - origin_m_[kk]) * inv_bin);
        ++counts[offset_[kk] + std::clamp(bin, 0, bins_[kk] - 1)];
      }
    }
  });
  double sum_squares = 0.0;
  const double inv_n = 1.0 / static_cast<double>(n);
  for (int k = 0; k < k_count; ++k) {
    const auto kk = static_cast<std::size_t>(k);
    const int bins = bins_[kk];
    double* cdf = point_cdf_.data() + offset_[kk] + k;
    long long cumulative = 0;
    cdf[0] = 0.0;
    for (int i = 0; i < bins; ++i) {
      for (int chunk = 0; chunk < chunks; ++chunk)
        cumulative += counts_[static_cast<std::size_t>(chunk) * static_cast<std::size_t>(total_bins_) +
                              static_cast<std::size_t>(offset_[kk] + i)];
      cdf[i + 1] = static_cast<double>(cumulative) * inv_n;
    }
    cdf[bins] = 1.0;
    const double w2 = transport1d(cdf, target_cdf_.data() + offset_[kk] + k, bins, bin_m_);
    directional_[kk] = w2;
    sum_squares += w2 * w2;
  }
  return std::sqrt(sum_squares / k_count);
}

double SlicedWasserstein::transport1d(const double* cdf_a, const double* cdf_b, int bins, double bin_m) {
  // Both quantile functions are linear between the breakpoints {cdf_a[i]} U {cdf_b[j]}: the integral
  // of their squared difference over each piece is (dq / 3)(d0^2 + d0 d1 + d1^2).
  double q = 0.0, total = 0.0;
  int ia = 0, ib = 0;
  const auto skip = [&](const double* cdf, int& i) {
    while (i < bins && cdf[i + 1] <= q) ++i;
  };
  const auto quantile = [&](const double* cdf, int i, double level) {
    return (i + (level - cdf[i]) / (cdf[i + 1] - cdf[i])) * bin_m;
  };
  skip(cdf_a, ia);
  skip(cdf_b, ib);
  while (ia < bins && ib < bins) {
    const double next = std::min(cdf_a[ia + 1], cdf_b[ib + 1]);
    const double d0 = quantile(cdf_a, ia, q) - quantile(cdf_b, ib, q);
    const double d1 = quantile(cdf_a, ia, next) - quantile(cdf_b, ib, next);
    total += (next - q) * (d0 * d0 + d0 * d1 + d1 * d1) / 3.0;
    q = next;
    skip(cdf_a, ia);
    skip(cdf_b, ib);
  }
  return std::sqrt(std::max(0.0, total));
}

}  // namespace swarm::control

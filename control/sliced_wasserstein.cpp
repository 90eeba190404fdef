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
  if (options.directions < 2 || options.directions > kMaxDirections)
    throw ContractError("SlicedWasserstein: directions = " + std::to_string(options.directions) + ", need 2.." + std::to_string(kMaxDirections));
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

// Blocks of points: the bins of a block direction by direction (a loop over contiguous coordinates
// that vectorises), then counted point by point (16 different counters between two increments of one
// direction's, which keeps the increments from waiting on each other). Cloned for AVX2 without FMA:
// the same bins as the SSE2 build.
__attribute__((target_clones("avx2", "default")))
void SlicedWasserstein::countProjections(const double* points, Eigen::Index n, int* counts) const {
  constexpr int kBlock = 32;
  const int k_count = options_.directions;
  const double inv_bin = 1.0 / bin_m_, w = grid_.width_m, h = grid_.height_m;
  const double* const cos = cos_.data();
  const double* const sin = sin_.data();
  const double* const origin = origin_m_.data();
  const int* const offset = offset_.data();
  const int* const bins = bins_.data();
  double x[kBlock], y[kBlock];
  int index[kMaxDirections * kBlock];
  for (Eigen::Index b = 0; b < n; b += kBlock) {
    const int m = static_cast<int>(std::min<Eigen::Index>(kBlock, n - b));
    for (int j = 0; j < m; ++j) {
      x[j] = std::clamp(points[2 * (b + j)], 0.0, w);
      y[j] = std::clamp(points[2 * (b + j) + 1], 0.0, h);
    }
    for (int k = 0; k < k_count; ++k) {
      const double c = cos[k], s = sin[k], o = origin[k];
      const int first = offset[k], last = bins[k] - 1;
      int* const row = index + k * kBlock;
      for (int j = 0; j < m; ++j)
        row[j] = first + std::clamp(static_cast<int>((x[j] * c + y[j] * s - o) * inv_bin), 0, last);
    }
    for (int j = 0; j < m; ++j)
      for (int k = 0; k < k_count; ++k) ++counts[index[k * kBlock + j]];
  }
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
  const double* p = points_m.data();
  defaultThreadPool().run(chunks, [&](int chunk) {
    int* counts = counts_.data() + static_cast<std::size_t>(chunk) * static_cast<std::size_t>(total_bins_);
    std::fill(counts, counts + total_bins_, 0);
    const Eigen::Index begin = n * chunk / chunks, end = n * (chunk + 1) / chunks;
    countProjections(p + 2 * begin, end - begin, counts);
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
  if (ia >= bins || ib >= bins) return 0.0;
  // Each piece starts where the last ended: a quantile is carried over, or (where its CDF was passed)
  // at a node, so one division per piece instead of four, with the same values.
  double qa = quantile(cdf_a, ia, q), qb = quantile(cdf_b, ib, q);
  while (ia < bins && ib < bins) {
    const double end_a = cdf_a[ia + 1], end_b = cdf_b[ib + 1];
    const double next = std::min(end_a, end_b);
    const double qa1 = end_a == next ? (ia + 1.0) * bin_m : quantile(cdf_a, ia, next);
    const double qb1 = end_b == next ? (ib + 1.0) * bin_m : quantile(cdf_b, ib, next);
    const double d0 = qa - qb, d1 = qa1 - qb1;
    total += (next - q) * (d0 * d0 + d0 * d1 + d1 * d1) / 3.0;
    q = next;
    const int ia_before = ia, ib_before = ib;
    skip(cdf_a, ia);
    skip(cdf_b, ib);
    qa = ia == ia_before ? qa1 : ia * bin_m;  // a passed CDF node is exactly q: the quantile is the node
    qb = ib == ib_before ? qb1 : ib * bin_m;
  }
  return std::sqrt(std::max(0.0, total));
}

}  // namespace swarm::control

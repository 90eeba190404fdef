#include <swarm/control/sliced_wasserstein.hpp>

#include <swarm/common/derived_size.hpp>
#include <swarm/common/lanes.hpp>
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
// Cells: points per chunk of the sub-cell count (each chunk its own counts), sub-cell rows per chunk
// of the projection (each its own fine-node counts), and fine nodes per bin.
constexpr long long kCellPointsPerChunk = 131072;
constexpr int kCellMaxChunks = 4;
constexpr long long kSubcellRowsPerChunk = 64;
constexpr int kProjectionMaxChunks = 8;
constexpr int kFinePerBin = 4;
constexpr int kCellBlock = 64;  // points or sub-cells whose indices are computed together

// f(k) for every direction (or group). Each is computed alone, so running them on the pool changes
// nothing but the time; below kParallelWork operations in all, waking the pool costs more than it saves.
constexpr long long kParallelWork = 65536;
template <class F>
void forEachDirection(long long work, int directions, F&& f) {
  if (work >= kParallelWork)
    defaultThreadPool().run(directions, f);
  else
    for (int k = 0; k < directions; ++k) f(k);
}

// Up to kLanes directions' 1-D transports at once, one per lane of GCC vector types (cloned for
// AVX2): a lane does exactly the arithmetic of a merge alone, whichever lanes run beside it, and the
// chains of dependent loads of different lanes overlap. Both quantile functions are linear between
// the breakpoints {cdf_a[i]} U {cdf_b[j]}: the integral of their squared difference over a piece is
// (dq / 3)(d0^2 + d0 d1 + d1^2). A piece ends where one CDF (or both) reaches its next node, whose
// quantile is then the node (x / x = 1 in the formula): one division per piece, and the quantiles at
// a piece's end start the next. An empty bin is passed as a piece of length 0. bins[l] = 0: unused.
constexpr int kLaneWidth = 4, kLaneGroups = 4, kLanes = kLaneWidth * kLaneGroups;

// cdf[l][i[l]] for the live lanes (0 for the others, which read cdf[l][0]).
inline void gatherLanes(const double* const* cdf, const LaneInts& i, const LaneInts& live, Lanes& out) {
  out = Lanes{cdf[0][live[0] ? i[0] : 0], cdf[1][live[1] ? i[1] : 0], cdf[2][live[2] ? i[2] : 0],
              cdf[3][live[3] ? i[3] : 0]};
}

__attribute__((target_clones("avx2", "default")))
void transportLanes(const double* const* cdf_a, const double* const* cdf_b, const int* bins, double bin_m,
                    double* w2_out) {
  constexpr int G = kLaneGroups;
  LaneInts ia[G], ib[G], last[G], live[G];
  Lanes start_a[G], start_b[G], end_a[G], end_b[G], node_a[G], node_b[G], q[G], total[G], qa[G], qb[G];
  const Lanes w = {bin_m, bin_m, bin_m, bin_m}, zero = {0, 0, 0, 0}, one = {1, 1, 1, 1}, three = {3, 3, 3, 3};
  for (int g = 0; g < G; ++g) {
    const double* const* a = cdf_a + kLaneWidth * g;
    const double* const* b = cdf_b + kLaneWidth * g;
    const int* n = bins + kLaneWidth * g;
    for (int l = 0; l < kLaneWidth; ++l) {
      long long i = 0, j = 0;
      while (i < n[l] && a[l][i + 1] <= 0.0) ++i;  // bins empty from the start
      while (j < n[l] && b[l][j + 1] <= 0.0) ++j;
      ia[g][l] = i, ib[g][l] = j, last[g][l] = n[l];
      node_a[g][l] = static_cast<double>(i), node_b[g][l] = static_cast<double>(j);
    }
    live[g] = (ia[g] < last[g]) & (ib[g] < last[g]);
    const LaneInts ia1 = ia[g] + 1, ib1 = ib[g] + 1;
    gatherLanes(a, ia[g], live[g], start_a[g]);
    gatherLanes(b, ib[g], live[g], start_b[g]);
    gatherLanes(a, ia1, live[g], end_a[g]);
    gatherLanes(b, ib1, live[g], end_b[g]);
    q[g] = zero, total[g] = zero;
    qa[g] = (node_a[g] + (q[g] - start_a[g]) / (end_a[g] - start_a[g])) * w;
    qb[g] = (node_b[g] + (q[g] - start_b[g]) / (end_b[g] - start_b[g])) * w;
  }
  for (;;) {
    LaneInts any = live[0];
    for (int g = 1; g < G; ++g) any |= live[g];
    if ((any[0] | any[1] | any[2] | any[3]) == 0) break;
    for (int g = 0; g < G; ++g) {
      const LaneInts a_ends = end_a[g] <= end_b[g], b_ends = end_b[g] <= end_a[g];
      const Lanes next = a_ends ? end_a[g] : end_b[g];
      // The other CDF's quantile at next (b's if both end: then unused).
      const Lanes inner = ((a_ends ? node_b[g] : node_a[g]) + (a_ends ? next - start_b[g] : next - start_a[g]) /
                                                                  (a_ends ? end_b[g] - start_b[g] : end_a[g] - start_a[g])) * w;
      const Lanes qa1 = a_ends ? (node_a[g] + one) * w : inner;
      const Lanes qb1 = b_ends ? (node_b[g] + one) * w : inner;
      const Lanes d0 = qa[g] - qb[g], d1 = qa1 - qb1;
      total[g] += live[g] ? (next - q[g]) * (d0 * d0 + d0 * d1 + d1 * d1) / three : zero;
      q[g] = next, qa[g] = qa1, qb[g] = qb1;
      ia[g] -= a_ends & live[g], ib[g] -= b_ends & live[g];  // (true is -1)
      node_a[g] = a_ends ? node_a[g] + one : node_a[g], node_b[g] = b_ends ? node_b[g] + one : node_b[g];
      start_a[g] = a_ends ? end_a[g] : start_a[g], start_b[g] = b_ends ? end_b[g] : start_b[g];
      live[g] &= (ia[g] < last[g]) & (ib[g] < last[g]);
      const LaneInts ia1 = ia[g] + 1, ib1 = ib[g] + 1;
      gatherLanes(cdf_a + kLaneWidth * g, ia1, live[g], end_a[g]);
      gatherLanes(cdf_b + kLaneWidth * g, ib1, live[g], end_b[g]);
    }
  }
  for (int g = 0; g < G; ++g)
    for (int l = 0; l < kLaneWidth; ++l) w2_out[kLaneWidth * g + l] = std::sqrt(std::max(0.0, total[g][l]));
}

// Counts each point in its sub-cell (blocks: the indices vectorise, the increments do not).
__attribute__((target_clones("avx2", "default")))
void countSubcells(const double* points, Eigen::Index n, double inv_ax, double inv_ay, int nx, int ny, int* counts) {
  const double last_x = nx - 1, last_y = ny - 1;
  int index[kCellBlock];
  for (Eigen::Index b = 0; b < n; b += kCellBlock) {
    const int m = static_cast<int>(std::min<Eigen::Index>(kCellBlock, n - b));
    for (int j = 0; j < m; ++j) {
      const int ix = static_cast<int>(std::clamp(points[2 * (b + j)] * inv_ax, 0.0, last_x));
      const int iy = static_cast<int>(std::clamp(points[2 * (b + j) + 1] * inv_ay, 0.0, last_y));
      index[j] = iy * nx + ix;
    }
    for (int j = 0; j < m; ++j) ++counts[index[j]];
  }
}

// Adds each sub-cell's count of rows [row0, row1) at the fine node nearest its projected lower corner,
// for every direction.
__attribute__((target_clones("avx2", "default")))
void projectSubcells(const int* counts, int nx, int row0, int row1, double ax, double ay, int k_count,
                     const double* cos, const double* sin, const double* corner, const int* first,
                     const int* last, double inv_fine, int* fine) {
  double x[kCellBlock];
  int index[SlicedWasserstein::kMaxDirections * kCellBlock];
  for (int iy = row0; iy < row1; ++iy) {
    const int* row = counts + static_cast<std::size_t>(iy) * nx;
    const double y = iy * ay;
    for (int b = 0; b < nx; b += kCellBlock) {
      const int m = std::min(kCellBlock, nx - b);
      for (int j = 0; j < m; ++j) x[j] = (b + j) * ax;
      for (int k = 0; k < k_count; ++k) {
        const double c = cos[k], s = sin[k], o = corner[k];
        const int f0 = first[k], fl = last[k];
        int* const out = index + k * kCellBlock;
        for (int j = 0; j < m; ++j) out[j] = f0 + std::min(static_cast<int>((x[j] * c + y * s + o) * inv_fine + 0.5), fl);
      }
      for (int j = 0; j < m; ++j) {
        const int count = row[b + j];
        if (count == 0) continue;
        for (int k = 0; k < k_count; ++k) fine[index[k * kCellBlock + j]] += count;
      }
    }
  }
}

double sliceAngle(int k, int directions) { return (k + 0.5) * std::numbers::pi / directions; }

// Bins of direction k: the projection of the arena [lo, hi] in bins of width bin_m (in double: an
// arena far longer than its cells are wide would overflow int).
double directionBins(const Grid& grid, double c, double s, double bin_m) {
  const double lo = std::min(0.0, grid.width_m * c), hi = std::max(0.0, grid.width_m * c) + grid.height_m * s;
  return std::max(1.0, std::ceil((hi - lo) / bin_m - 1e-9));
}

}  // namespace

void SlicedWasserstein::checkSizes(const Grid& grid, int max_points, const SlicedWassersteinOptions& options,
                                   const std::string& cause) {
  const double bin_m = std::min(grid.dx(), grid.dy()) / options.bins_per_cell;
  double bins = 0.0;
  for (int k = 0; k < options.directions; ++k) {
    const double angle = sliceAngle(k, options.directions);
    bins += directionBins(grid, std::cos(angle), std::sin(angle), bin_m);
  }
  const double chunks = chunkCount(std::max(1, max_points), kPointsPerChunk, kMaxChunks);
  const std::string what = "the sliced Wasserstein distance's " + std::to_string(options.directions) +
                           " projections (bins of " + formatNumber(bin_m) + " m)";
  requireDerivedSize(chunks * bins, kMaxDerivedElements, what + " for " + std::to_string(max_points) + " points", cause);
  const double sub_rows = static_cast<double>(grid.ny) * options.bins_per_cell;
  const double projection_chunks = chunkCount(static_cast<long long>(sub_rows), kSubcellRowsPerChunk, kProjectionMaxChunks);
  requireDerivedSize(projection_chunks * (kFinePerBin * bins + options.directions), kMaxDerivedElements,
                     what + " at a quarter bin", cause);
}

SlicedWasserstein::SlicedWasserstein(const Grid& grid, int max_points, SlicedWassersteinOptions options)
    : grid_(grid), options_(options), max_points_(max_points) {
  if (options.directions < 2 || options.directions > kMaxDirections)
    throw ContractError("SlicedWasserstein: directions = " + std::to_string(options.directions) + ", need 2.." + std::to_string(kMaxDirections));
  if (options.bins_per_cell < 1 || options.bins_per_cell > 64)
    throw ContractError("SlicedWasserstein: bins_per_cell = " + std::to_string(options.bins_per_cell) +
                        ", need 1..64");
  if (max_points < 1) throw ContractError("SlicedWasserstein: max_points must be >= 1");
  validateGrid(grid);
  checkSizes(grid, max_points, options, "a grid of " + std::to_string(grid.nx) + " x " + std::to_string(grid.ny) +
                                            " cells over " + formatNumber(grid.width_m) + " m x " +
                                            formatNumber(grid.height_m) + " m");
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
    const auto kk = static_cast<std::size_t>(k);
    cos_[kk] = c;
    sin_[kk] = s;
    origin_m_[kk] = std::min(0.0, grid.width_m * c);
    bins_[kk] = static_cast<int>(directionBins(grid, c, s, bin_m_));
    offset_[kk] = total_bins_;
    total_bins_ += bins_[kk];
  }
  target_cdf_.assign(static_cast<std::size_t>(total_bins_ + k_count), 0.0);
  point_cdf_.assign(target_cdf_.size(), 0.0);
  spline_.assign(3 * static_cast<std::size_t>(total_bins_), 0.0);
  chunks_ = chunkCount(max_points, kPointsPerChunk, kMaxChunks);
  sub_nx_ = grid.nx * options.bins_per_cell;
  sub_ny_ = grid.ny * options.bins_per_cell;
  const double ax = grid.dx() / options.bins_per_cell, ay = grid.dy() / options.bins_per_cell;
  for (int k = 0; k < k_count; ++k) {
    const auto kk = static_cast<std::size_t>(k);
    cells_bound_m_ = std::max(cells_bound_m_, ax * std::abs(cos_[kk]) + ay * sin_[kk]);
  }
  cells_bound_m_ += bin_m_ / (2.0 * kFinePerBin) + bin_m_;
  // Buffers for the method(s) this instance can use only: Cells holds grids of sub-cells.
  if (methodFor(max_points) == SlicedMethod::Cells || options.method == SlicedMethod::Cells) buildCells();
  if (methodFor(1) == SlicedMethod::Points || methodFor(max_points) == SlicedMethod::Points)
    counts_.assign(static_cast<std::size_t>(chunks_) * static_cast<std::size_t>(total_bins_), 0);
}

SlicedMethod SlicedWasserstein::methodFor(Eigen::Index n) const {
  if (options_.method != SlicedMethod::Auto) return options_.method;
  const double subcells = static_cast<double>(sub_nx_) * static_cast<double>(sub_ny_);
  return static_cast<double>(n) >= kSlicedCellsPointsPerSubcell * subcells ? SlicedMethod::Cells : SlicedMethod::Points;
}

void SlicedWasserstein::buildCells() {
  const int k_count = options_.directions;
  const std::size_t subcells = static_cast<std::size_t>(sub_nx_) * static_cast<std::size_t>(sub_ny_);
  if (subcells > (std::size_t{1} << 30))
    throw ContractError("SlicedWasserstein: " + std::to_string(subcells) + " sub-cells are too many for Cells");
  cell_counts_.assign(static_cast<std::size_t>(chunkCount(max_points_, kCellPointsPerChunk, kCellMaxChunks)) * subcells, 0);
  fine_offset_.resize(static_cast<std::size_t>(k_count));
  fine_nodes_.resize(static_cast<std::size_t>(k_count));
  spread_offset_.resize(static_cast<std::size_t>(k_count));
  spread_taps_.resize(static_cast<std::size_t>(k_count));
  spread_cdf_.clear();
  total_fine_ = 0;
  const double ax = grid_.dx() / options_.bins_per_cell, ay = grid_.dy() / options_.bins_per_cell;
  const double fine_m = bin_m_ / kFinePerBin;
  for (int k = 0; k < k_count; ++k) {
    const auto kk = static_cast<std::size_t>(k);
    fine_nodes_[kk] = bins_[kk] * kFinePerBin + 1;
    fine_offset_[kk] = total_fine_;
    total_fine_ += fine_nodes_[kk];
    // CDF of a unit mass uniform over a sub-cell, projected (a trapezoid from 0 to wa + wb), at u:
    // [r(u) - r(u - wa) - r(u - wb) + r(u - wa - wb)] / (wa wb), r(v) = max(v, 0)^2 / 2.
    const double wa = ax * std::abs(cos_[kk]), wb = ay * sin_[kk];
    const auto r = [](double v) { return v > 0.0 ? 0.5 * v * v : 0.0; };
    spread_offset_[kk] = static_cast<int>(spread_cdf_.size());
    int taps = 0;
    for (; taps * fine_m < wa + wb; ++taps) {
      const double u = taps * fine_m;
      spread_cdf_.push_back((r(u) - r(u - wa) - r(u - wb) + r(u - wa - wb)) / (wa * wb));
    }
    spread_taps_[kk] = taps;
  }
  const int projection_chunks = chunkCount(sub_ny_, kSubcellRowsPerChunk, kProjectionMaxChunks);
  fine_counts_.assign(static_cast<std::size_t>(projection_chunks) * static_cast<std::size_t>(total_fine_), 0);
  prefix_.assign(static_cast<std::size_t>(total_fine_ + k_count), 0);
}

double SlicedWasserstein::directionAngle(int k) const { return sliceAngle(k, options_.directions); }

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
  // Directions on the pool (each writes its own bins) where the grid is large.
  forEachDirection(4LL * grid_.nx * grid_.ny * options_.directions, options_.directions, [&](int k) {
    const auto kk = static_cast<std::size_t>(k);
    const double c = cos_[kk], s = sin_[kk], origin = origin_m_[kk];
    const int bins = bins_[kk];
    double* spline = spline_.data() + 3 * static_cast<std::size_t>(offset_[kk]);
    std::fill(spline, spline + 3 * static_cast<std::size_t>(bins), 0.0);
    const double width_x = dx * std::abs(c), width_y = dy * s;
    const double inv_area = 1.0 / (width_x * width_y);
    const auto deposit = [&](double b, double weight) {
      const int bin = static_cast<int>(std::max(0.0, b / bin_m_));  // the floor (std::floor is a call without SSE4.1)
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
  });
}

double SlicedWasserstein::distance(const PointArray& points_m) {
  const Eigen::Index n = points_m.rows();
  if (n < 1 || n > max_points_)
    throw ContractError("SlicedWasserstein::distance: " + std::to_string(n) + " points, need 1.." +
                        std::to_string(max_points_));
  last_method_ = methodFor(n);
  if (last_method_ == SlicedMethod::Cells)
    cellCdfs(points_m);
  else
    pointCdfs(points_m);
  const int k_count = options_.directions;
  const int blocks = (k_count + kLanes - 1) / kLanes;
  forEachDirection(2LL * total_bins_, blocks, [&](int block) {
    const double* a[kLanes];
    const double* b[kLanes];
    int bins[kLanes];
    double w2[kLanes];
    for (int l = 0; l < kLanes; ++l) {
      const int k = std::min(block * kLanes + l, k_count - 1);
      const auto kk = static_cast<std::size_t>(k);
      a[l] = point_cdf_.data() + offset_[kk] + k;
      b[l] = target_cdf_.data() + offset_[kk] + k;
      bins[l] = block * kLanes + l < k_count ? bins_[kk] : 0;
    }
    transportLanes(a, b, bins, bin_m_, w2);
    for (int l = 0; l < kLanes && block * kLanes + l < k_count; ++l) directional_[static_cast<std::size_t>(block * kLanes + l)] = w2[l];
  });
  double sum_squares = 0.0;
  for (const double w2 : directional_) sum_squares += w2 * w2;
  return std::sqrt(sum_squares / k_count);
}


void SlicedWasserstein::pointCdfs(const PointArray& points_m) {
  const Eigen::Index n = points_m.rows();
  const int chunks = chunkCount(n, kPointsPerChunk, kMaxChunks);
  const double* p = points_m.data();
  defaultThreadPool().run(chunks, [&](int chunk) {
    int* counts = counts_.data() + static_cast<std::size_t>(chunk) * static_cast<std::size_t>(total_bins_);
    std::fill(counts, counts + total_bins_, 0);
    const Eigen::Index begin = n * chunk / chunks, end = n * (chunk + 1) / chunks;
    countProjections(p + 2 * begin, end - begin, counts);
  });
  const double inv_n = 1.0 / static_cast<double>(n);
  forEachDirection(static_cast<long long>(total_bins_) * chunks, options_.directions, [&](int k) {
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
  });
}

void SlicedWasserstein::cellCdfs(const PointArray& points_m) {
  if (fine_counts_.empty()) throw ContractError("SlicedWasserstein: Cells on an instance not built for it");
  const Eigen::Index n = points_m.rows();
  ThreadPool& pool = defaultThreadPool();
  const std::size_t subcells = static_cast<std::size_t>(sub_nx_) * static_cast<std::size_t>(sub_ny_);
  const double ax = grid_.dx() / options_.bins_per_cell, ay = grid_.dy() / options_.bins_per_cell;
  // 1. Points into sub-cells, a count grid per chunk of points, summed into the first (integers:
  //    the same in any order).
  const int chunks = chunkCount(n, kCellPointsPerChunk, kCellMaxChunks);
  const double* p = points_m.data();
  pool.run(chunks, [&](int chunk) {
    int* counts = cell_counts_.data() + static_cast<std::size_t>(chunk) * subcells;
    std::fill(counts, counts + subcells, 0);
    const Eigen::Index begin = n * chunk / chunks, end = n * (chunk + 1) / chunks;
    countSubcells(p + 2 * begin, end - begin, 1.0 / ax, 1.0 / ay, sub_nx_, sub_ny_, counts);
  });
  const int row_chunks = chunkCount(sub_ny_, kSubcellRowsPerChunk, kProjectionMaxChunks);
  const auto rows = [&](int chunk, int& r0, int& r1) {
    r0 = static_cast<int>(static_cast<long long>(sub_ny_) * chunk / row_chunks);
    r1 = static_cast<int>(static_cast<long long>(sub_ny_) * (chunk + 1) / row_chunks);
  };
  if (chunks > 1)
    pool.run(row_chunks, [&](int chunk) {
      int r0, r1;
      rows(chunk, r0, r1);
      int* const sum = cell_counts_.data();
      for (int c = 1; c < chunks; ++c) {
        const int* counts = cell_counts_.data() + static_cast<std::size_t>(c) * subcells;
        for (std::size_t i = static_cast<std::size_t>(r0) * sub_nx_; i < static_cast<std::size_t>(r1) * sub_nx_; ++i)
          sum[i] += counts[i];
      }
    });
  // 2. Each sub-cell's count at the fine node of its projected lower corner, per chunk of rows.
  const int k_count = options_.directions;
  double corner[kMaxDirections];
  int last[kMaxDirections];
  for (int k = 0; k < k_count; ++k) {
    const auto kk = static_cast<std::size_t>(k);
    corner[k] = std::min(0.0, ax * cos_[kk]) - origin_m_[kk];
    last[k] = fine_nodes_[kk] - 1;
  }
  const double inv_fine = kFinePerBin / bin_m_;
  pool.run(row_chunks, [&](int chunk) {
    int r0, r1;
    rows(chunk, r0, r1);
    int* const fine = fine_counts_.data() + static_cast<std::size_t>(chunk) * static_cast<std::size_t>(total_fine_);
    std::fill(fine, fine + total_fine_, 0);
    projectSubcells(cell_counts_.data(), sub_nx_, r0, r1, ax, ay, k_count, cos_.data(), sin_.data(), corner,
                    fine_offset_.data(), last, inv_fine, fine);
  });
  // 3. Per direction, the CDF at the bin nodes: the fine nodes a whole trapezoid below count fully,
  //    the few within one count by the trapezoid's CDF (a fixed-order sum: any thread count).
  const double inv_n = 1.0 / static_cast<double>(n);
  forEachDirection(static_cast<long long>(total_fine_) * row_chunks, k_count, [&](int k) {
    const auto kk = static_cast<std::size_t>(k);
    const int nodes = fine_nodes_[kk], bins = bins_[kk], taps = spread_taps_[kk];
    const double* spread = spread_cdf_.data() + spread_offset_[kk];
    long long* const prefix = prefix_.data() + fine_offset_[kk] + k;  // prefix[i]: counts at fine nodes below i
    prefix[0] = 0;
    for (int f = 0; f < nodes; ++f) {
      long long sum = 0;
      for (int chunk = 0; chunk < row_chunks; ++chunk)
        sum += fine_counts_[static_cast<std::size_t>(chunk) * static_cast<std::size_t>(total_fine_) +
                            static_cast<std::size_t>(fine_offset_[kk] + f)];
      prefix[f + 1] = prefix[f] + sum;
    }
    const auto count = [&](int f) { return static_cast<double>(prefix[f + 1] - prefix[f]); };
    double* cdf = point_cdf_.data() + offset_[kk] + k;
    cdf[0] = 0.0;
    for (int i = 1; i < bins; ++i) {
      const int top = i * kFinePerBin;  // the fine node at bin node i
      const int full = std::clamp(top - taps + 1, 0, nodes);
      double below = static_cast<double>(prefix[full]);
      for (int d = 1; d < taps; ++d)
        if (top - d >= full && top - d < nodes) below += count(top - d) * spread[d];
      // Rounding: keep the CDF monotone and within [0, 1].
      cdf[i] = std::clamp(below * inv_n, cdf[i - 1], 1.0);
    }
    cdf[bins] = 1.0;
  });
}

double SlicedWasserstein::transport1d(const double* cdf_a, const double* cdf_b, int bins, double bin_m) {
  const double* a[kLanes];
  const double* b[kLanes];
  int lane_bins[kLanes] = {bins};  // lane 0 only
  double w2[kLanes];
  std::fill(a, a + kLanes, cdf_a);
  std::fill(b, b + kLanes, cdf_b);
  transportLanes(a, b, lane_bins, bin_m, w2);
  return w2[0];
}

}  // namespace swarm::control

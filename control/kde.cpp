// Reflected Gaussian KDE. The three images of a sample along one axis (X, -X, 2L - X) are the
// method of images for a reflecting wall; across two axes the nine 2-D images factor into
// (x images) x (y images), so the 2-D reflected kernel is the outer product of two 1-D
// reflected kernels. The fast path exploits that and truncates each 1-D kernel.
#include <swarm/control/kde.hpp>

#include <swarm/common/lanes.hpp>
#include <swarm/common/parallel.hpp>
#include <swarm/common/stop.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <numbers>
#include <string>

namespace swarm::control {

namespace {

// Each 1-D kernel is cut at this many bandwidths. The largest dropped weight is
// exp(-6^2 / 2) = 1.5e-8 of the peak per image (at most two images reach a cell), far below
// kKdeRelativeErrorBound; 5.5 bandwidths (2.7e-7 per image) would leave too little margin.
constexpr double kTruncationBandwidths = 6.0;

// A cell that underflows to 0 (every robot far away) is lifted to this fraction of the
// uniform density, so that p_hat stays strictly positive and the feedback law finite.
constexpr double kFloorFractionOfUniform = 1e-12;

void requireBandwidth(double bandwidth_m) {
  if (!std::isfinite(bandwidth_m) || bandwidth_m <= 0.0)
    throw InputError("KDE bandwidth h = " + std::to_string(bandwidth_m) +
                     " m: must be finite and > 0");
}

// Robots a hair outside the walls (contact slop) are counted at the wall: the images are only
// mass-preserving for samples inside [0, L].
double clampToArena(double v, double extent_m, Eigen::Index robot) {
  if (!std::isfinite(v))
    throw ContractError("KDE: robot " + std::to_string(robot) + " has a non-finite position");
  return std::clamp(v, 0.0, extent_m);
}

// One axis of the reflected kernel: n cells of dx over [0, extent], bandwidth h, cut at reach.
struct AxisKernel {
  double dx_m, extent_m, h_m, reach_m;
  int n;
  double d;          // dx / h
  const double* q;   // q[m] = exp(-(m d)^2 / 2) for m < longestRun(), a multiple of 8

  // The cells [lo, hi] of the unbounded axis (cell k centred at (k + 1/2) dx) within reach of x,
  // kept within the arena and its two mirror images, [-n, 2n).
  void runWithin(double x_m, int& lo, int& hi) const {
    lo = std::max(-n, static_cast<int>(std::ceil((x_m - reach_m) / dx_m - 0.5)));
    hi = std::min(2 * n - 1, static_cast<int>(std::floor((x_m + reach_m) / dx_m - 0.5)));
  }
};

// The most cells runWithin() gives (one more for the rounding of its two ends), rounded up to 8.
int longestRun(double reach_m, double d_m, int n) {
  const double cells = std::min<double>(3.0 * n, std::floor(2.0 * reach_m / d_m) + 2.0);  // in double: no int overflow
  return (static_cast<int>(cells) + 7) / 8 * 8;
}

// The samples whose kernels are built together: the exps of four are one vector's.
constexpr int kKernelLanes = 4;

// The reflected 1-D kernels (unnormalised) of `count` <= kKernelLanes samples: row j (rows + j *
// stride) gets the weights of its cells [lo, hi], those within reach of sample j, and zeros over the
// rest of the tiles of `tile` cells that [lo, hi] reaches, tiles t0[j] to t1[j] (none if t1 < t0).
// The three images of a sample (x, -x, 2L - x) are the method of images for reflecting walls, and
// cell k's mirror images are cells -1 - k and 2n - 1 - k of the unbounded axis (their centres are
// those of k reflected in the walls): so one run over the cells within reach of x, unbounded, is
// folded back into the arena, the part beyond each wall onto its mirror cells. Along the run,
// exp(-(u0 + m d)^2 / 2) = exp(-u0^2 / 2) exp(-u0 d)^m q[m], u0 the first cell's offset in
// bandwidths: two exps per sample (one vector of four for four samples), then four cells per two
// multiplies. ext: kKernelLanes runs of `ext_stride` >= longestRun() doubles, scratch.
__attribute__((target_clones("avx2", "default")))
void fillReflectedWeights(const AxisKernel& a, int count, const double* x_m, double* rows, std::size_t stride,
                          int tile, double* ext, std::size_t ext_stride, int* t0, int* t1) {
  int run_lo[kKernelLanes] = {0, 0, 0, 0}, run_hi[kKernelLanes] = {-1, -1, -1, -1};
  Lanes u0 = {0.0, 0.0, 0.0, 0.0};
  for (int j = 0; j < count; ++j) {
    a.runWithin(x_m[j], run_lo[j], run_hi[j]);
    u0[j] = ((run_lo[j] + 0.5) * a.dx_m - x_m[j]) / a.h_m;
  }
  const Lanes g_arg = -0.5 * u0 * u0, e_arg = -u0 * a.d;
  Lanes g, e;
  expLanes(g_arg, g);
  expLanes(e_arg, e);
  const int n = a.n;
  const Lanes zero = {0.0, 0.0, 0.0, 0.0};
  for (int j = 0; j < count; ++j) {
    const int lo_e = run_lo[j], hi_e = run_hi[j];
    const int lo = std::max(lo_e, 0), hi = std::min(hi_e, n - 1);
    double* const row = rows + j * stride;
    t0[j] = lo / tile;
    t1[j] = lo <= hi ? hi / tile : t0[j] - 1;
    if (t1[j] < t0[j]) continue;  // no cell within reach (a bandwidth far below the cells)
    // The first and last tile zeroed, the run written over them (the ones between it covers).
    for (int c = 0; c < tile; c += 4) {
      storeLanes(row + t0[j] * tile + c, zero);
      storeLanes(row + t1[j] * tile + c, zero);
    }
    // A run inside the arena is written in place, else into the scratch, then copied and folded.
    double* const w = lo_e >= 0 && hi_e < n ? row + lo_e : ext + j * ext_stride;
    // Two chains of powers, eight cells a step, the last vector's cells stored one by one. The lanes
    // past the run's end may overflow (a coarse grid's e is huge): never stored.
    const double e1 = e[j], e2 = e1 * e1, e3 = e2 * e1, e4 = e2 * e2, e8 = e4 * e4;
    Lanes p0 = {g[j], g[j] * e1, g[j] * e2, g[j] * e3};
    Lanes p1 = p0 * e4;
    const int cells = hi_e - lo_e + 1;
    int m = 0;
    for (; m + 8 <= cells; m += 8) {
      Lanes q0, q1;
      loadLanes(a.q + m, q0);
      loadLanes(a.q + m + 4, q1);
      storeLanes(w + m, p0 * q0);
      storeLanes(w + m + 4, p1 * q1);
      p0 *= e8;
      p1 *= e8;
    }
    if (m + 4 <= cells) {
      Lanes q0;
      loadLanes(a.q + m, q0);
      storeLanes(w + m, p0 * q0);
      p0 = p1;
      m += 4;
    }
    if (m < cells) {
      Lanes q0;
      loadLanes(a.q + m, q0);
      const Lanes last = p0 * q0;
      for (int k = 0; k < cells - m; ++k) w[m + k] = last[k];
    }
    if (w != row + lo_e)
      for (int k = lo; k <= hi; ++k) row[k] = w[k - lo_e];
    // The run beyond each wall onto the mirror cells inside [lo, hi].
    for (int k = std::max(lo_e, -1 - hi); k <= std::min(-1, -1 - lo); ++k) row[-1 - k] += w[k - lo_e];
    for (int k = std::max(n, 2 * n - 1 - hi); k <= std::min(hi_e, 2 * n - 1 - lo); ++k)
      row[2 * n - 1 - k] += w[k - lo_e];
  }
}

// window[ky * stride + kx] += wy[ky] * wx[kx] (scratch and output never alias): the binned y pass.
// Cloned for AVX2 and dispatched at load time: the same multiplies and adds in the same order (no
// FMA), so results are bitwise those of the SSE2 build.
__attribute__((target_clones("avx2", "default")))
void addOuterProduct(const double* __restrict__ wy, int nwy, const double* __restrict__ wx, int nwx,
                     double* __restrict__ window, int stride) {
  for (int ky = 0; ky < nwy; ++ky) {
    double* __restrict__ row = window + static_cast<std::ptrdiff_t>(ky) * stride;
    const double wyk = wy[ky];
    for (int kx = 0; kx < nwx; ++kx) row[kx] += wyk * wx[kx];
  }
}

// The truncated sum in register tiles of kTileRows x kTileCols cells: every robot of a block whose
// window reaches a tile adds its weights there while the tile's sums stay in registers, instead of
// one load and one store of the grid per multiply-add. Each cell still adds the robots in index
// order, and a robot whose window misses a cell of the tile adds wy * 0 = +0 there (its padded
// weights are zero), which leaves a sum of non-negative terms bitwise unchanged: the result is that
// of one robot's outer product after another.
constexpr int kTileRows = 4;
constexpr int kTileCols = 8;

// tile[r * stride + c] += sum over robots j in `robots` (a bit set, summed in ascending j) of
// wy_j[r] * wx_j[c], r < kTileRows, c < kTileCols; robot j's weights start at wy + j * wy_stride and
// wx + j * wx_stride.
__attribute__((target_clones("avx2", "default")))
void accumulateTile(const double* __restrict__ wy, int wy_stride, const double* __restrict__ wx, int wx_stride,
                    std::uint64_t robots, double* __restrict__ tile, int stride) {
  Lanes acc[kTileRows][2];
  for (int r = 0; r < kTileRows; ++r) {
    std::memcpy(&acc[r][0], tile + static_cast<std::ptrdiff_t>(r) * stride, sizeof(Lanes));
    std::memcpy(&acc[r][1], tile + static_cast<std::ptrdiff_t>(r) * stride + 4, sizeof(Lanes));
  }
  while (robots != 0) {
    const int j = __builtin_ctzll(robots);
    robots &= robots - 1;
    const double* const y = wy + static_cast<std::ptrdiff_t>(j) * wy_stride;
    const double* const x = wx + static_cast<std::ptrdiff_t>(j) * wx_stride;
    Lanes x0, x1;
    std::memcpy(&x0, x, sizeof(Lanes));
    std::memcpy(&x1, x + 4, sizeof(Lanes));
    for (int r = 0; r < kTileRows; ++r) {
      const double yr = y[r];
      acc[r][0] += yr * x0;
      acc[r][1] += yr * x1;
    }
  }
  for (int r = 0; r < kTileRows; ++r) {
    std::memcpy(tile + static_cast<std::ptrdiff_t>(r) * stride, &acc[r][0], sizeof(Lanes));
    std::memcpy(tile + static_cast<std::ptrdiff_t>(r) * stride + 4, &acc[r][1], sizeof(Lanes));
  }
}

int roundUp(int n, int multiple) { return (n + multiple - 1) / multiple * multiple; }

void applyPositiveFloor(const Grid& grid, GridField& density) {
  const double floor = kFloorFractionOfUniform / (grid.width_m * grid.height_m);
  density = density.cwiseMax(floor);
}

}  // namespace

void estimateDensityExact(const Grid& grid, double bandwidth_m, const PointArray& positions_m,
                          GridField& density_out) {
  validateGrid(grid);
  requireBandwidth(bandwidth_m);
  density_out.setZero(grid.ny, grid.nx);
  const Eigen::Index n = positions_m.rows();
  if (n == 0) {
    density_out.setConstant(1.0 / (grid.width_m * grid.height_m));
    return;
  }
  const double inv_h = 1.0 / bandwidth_m;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double x = clampToArena(positions_m(i, 0), grid.width_m, i);
    const double y = clampToArena(positions_m(i, 1), grid.height_m, i);
    const double images_x[3] = {x, -x, 2.0 * grid.width_m - x};
    const double images_y[3] = {y, -y, 2.0 * grid.height_m - y};
    for (int iy = 0; iy < grid.ny; ++iy) {
      const double cy = grid.cellCenterY(iy);
      for (int ix = 0; ix < grid.nx; ++ix) {
        const double cx = grid.cellCenterX(ix);
        double sum = 0.0;
        for (const double sx : images_x)
          for (const double sy : images_y) {
            const double ux = (cx - sx) * inv_h, uy = (cy - sy) * inv_h;
            sum += std::exp(-0.5 * (ux * ux + uy * uy));
          }
        density_out(iy, ix) += sum;
      }
    }
  }
  // K(u) = exp(-|u|^2 / 2) / (2 pi); p_hat = sum K / (N h^2).
  density_out *= 1.0 / (2.0 * std::numbers::pi * static_cast<double>(n) * bandwidth_m *
                        bandwidth_m);
  applyPositiveFloor(grid, density_out);
}

namespace {

// Truncated: robots per chunk and the most chunks (a function of N only: results do not depend on
// the thread count). N <= 512 is one chunk: bitwise the original serial loop.
constexpr long long kTruncatedRobotsPerChunk = 512;
constexpr int kTruncatedMaxChunks = 8;
// Binned: robots per binning chunk, and the most chunks (each holds its own bin grid).
constexpr long long kBinnedRobotsPerChunk = 32768;
constexpr int kBinnedMaxChunks = 4;
// Truncated: robots per block (their weights are summed tile by tile; a tile's robots are a 64-bit set).
constexpr int kBlockRobots = 64;
// Rows of the output per chunk in the convolution and reduction passes (independent rows).
constexpr int kRowsPerChunk = 8;

// Cost model, in "multiply-adds", calibrated with tests/benchmarks/loop_bench (BM_Kde*): a
// truncated robot costs its window plus ~6 exps per axis, a binned robot ~ 16 (4 scattered adds,
// floor, clamp), the convolution its two banded passes.
constexpr double kTruncatedOverheadPerRobot = 120.0;
constexpr double kBinnedCostPerRobot = 16.0;

// How far a kernel reaches: 6 h, but never past a few arena sizes (only the images at -X and 2L - X
// are added, so farther reach adds nothing, and cell indices of a huge reach would overflow int).
double kernelReach(double bandwidth_m, const Grid& grid) {
  return std::min(kTruncationBandwidths * bandwidth_m, 4.0 * std::max(grid.width_m, grid.height_m));
}

int windowCells(double reach_m, double d_m, int n) {
  // In double first: a kernel far wider than the arena would overflow int.
  return static_cast<int>(std::min<double>(n, std::floor(2.0 * reach_m / d_m) + 1.0));
}

// sup over |u| of [max over r in [|u| - D, |u| + D] of max(1, r^2) exp(-r^2 / 2)] / exp(-|u|^2 / 4):
// the envelope constant A of docs/performance.md (bilinear interpolation error of the kernel
// over a bin of half-diagonal D bandwidths, against a Gaussian of bandwidth sqrt(2) h).
double binningEnvelopeConstant(double d_bw) {
  const auto e = [](double r) { return std::max(1.0, r * r) * std::exp(-0.5 * r * r); };
  double a = 0.0;
  // Beyond |u| = 16 the ratio is below 1e-20 for any bin of at most a bandwidth.
  for (int iu = 0; iu <= 1600; ++iu) {
    const double u = iu * 1e-2;  // the ratio at u' in [u, u + 0.01] is at most this one's
    const double lo = std::max(0.0, u - d_bw), hi = u + 1e-2 + d_bw;
    double sup = 0.0;
    if (lo >= std::sqrt(2.0)) {
      sup = e(lo);  // decreasing beyond sqrt 2
    } else {
      // |d/dr e| <= 1, so samples at spacing (hi - lo) / 64 miss at most half of that.
      for (int k = 0; k <= 64; ++k) sup = std::max(sup, e(lo + (hi - lo) * k / 64.0));
      sup += 0.5 * (hi - lo) / 64.0;
    }
    a = std::max(a, sup / std::exp(-0.25 * (u + 1e-2) * (u + 1e-2)));
  }
  return a;
}

}  // namespace

KernelDensityEstimator::KernelDensityEstimator(const Grid& grid, double bandwidth_m,
                                               int max_robots, KdeOptions options)
    : grid_(grid), bandwidth_m_(bandwidth_m), options_(options) {
  validateGrid(grid);
  requireBandwidth(bandwidth_m);
  if (max_robots < 0)
    throw ContractError("KDE max_robots = " + std::to_string(max_robots) + ": must be >= 0");
  if (options.bin_refinement < 1 || options.bin_refinement > 64)
    throw ContractError("KDE bin_refinement = " + std::to_string(options.bin_refinement) +
                     ": must be 1 to 64");
  max_robots_ = max_robots;
  const double reach_m = kernelReach(bandwidth_m, grid);
  const int wx = windowCells(reach_m, grid.dx(), grid.nx);
  const int wy = windowCells(reach_m, grid.dy(), grid.ny);
  truncated_cost_per_robot_ = static_cast<double>(wx) * wy + kTruncatedOverheadPerRobot;
  nbx_ = options.bin_refinement * grid.nx + 1;
  nby_ = options.bin_refinement * grid.ny + 1;
  const int tx = windowCells(reach_m, grid.dx() / options.bin_refinement, nbx_);
  const int ty = windowCells(reach_m, grid.dy() / options.bin_refinement, nby_);
  binned_fixed_cost_ = static_cast<double>(grid.ny) * nbx_ * ty +
                       static_cast<double>(grid.ny) * grid.nx * tx +
                       2.0 * static_cast<double>(nbx_) * nby_;

  binned_bound_ = computeBinnedBound();
  // Scratch for the largest N this estimator accepts, so estimate() never allocates.
  truncated_chunks_ = chunkCount(max_robots, kTruncatedRobotsPerChunk, kTruncatedMaxChunks);
  const bool may_truncate = options.method != KdeMethod::Binned;
  const int t_chunks = may_truncate ? truncated_chunks_ : 0;
  if (t_chunks > 0) {
    nx_pad_ = roundUp(grid.nx, kTileCols);
    ny_pad_ = roundUp(grid.ny, kTileRows);
    tiles_x_ = nx_pad_ / kTileCols;
    tiles_y_ = ny_pad_ / kTileRows;
    const auto per_chunk = [&](std::size_t count) { return static_cast<std::size_t>(t_chunks) * count; };
    block_x_.assign(per_chunk(2 * kBlockRobots), 0.0);
    block_wx_.assign(per_chunk(static_cast<std::size_t>(kBlockRobots) * nx_pad_), 0.0);
    block_wy_.assign(per_chunk(static_cast<std::size_t>(kBlockRobots) * ny_pad_), 0.0);
    // Per axis: the run factors q[m] and, per chunk, kKernelLanes runs of scratch.
    run_x_ = longestRun(reach_m, grid.dx(), grid.nx);
    run_y_ = longestRun(reach_m, grid.dy(), grid.ny);
    const auto factors = [&](double d_m, int count, std::vector<double>& q) {
      const double d = d_m / bandwidth_m;
      q.resize(static_cast<std::size_t>(count));
      for (int m = 0; m < count; ++m) q[static_cast<std::size_t>(m)] = std::exp(-0.5 * (m * d) * (m * d));
    };
    factors(grid.dx(), run_x_, run_factors_x_);
    factors(grid.dy(), run_y_, run_factors_y_);
    run_scratch_.assign(per_chunk(static_cast<std::size_t>(kKernelLanes) * (run_x_ + run_y_)), 0.0);
    tile_sets_.assign(per_chunk(static_cast<std::size_t>(tiles_x_) + tiles_y_), 0);
    // Chunk 0 sums straight into the result when the grid needs no padding.
    const bool padded = nx_pad_ != grid.nx || ny_pad_ != grid.ny;
    partial_grids_.assign(static_cast<std::size_t>(t_chunks - (padded ? 0 : 1)) * nx_pad_ * ny_pad_, 0.0);
  }
  chunk_counts_.assign(static_cast<std::size_t>(std::max(kTruncatedMaxChunks, kBinnedMaxChunks)), 0);
  if (methodFor(max_robots) == KdeMethod::Binned || options.method == KdeMethod::Binned)
    buildBinnedKernels();
}

void KernelDensityEstimator::buildBinnedKernels() {
  binned_chunks_ = chunkCount(max_robots_, kBinnedRobotsPerChunk, kBinnedMaxChunks);
  bins_.assign(static_cast<std::size_t>(binned_chunks_) * nbx_ * nby_, 0.0);
  // Per output row (the convolution) or per chunk of 32 node rows (coarsening another's bins).
  row_scratch_.assign(static_cast<std::size_t>(std::max(grid_.ny, (nby_ + 31) / 32)) * nbx_, 0.0);
  const double reach_m = kernelReach(bandwidth_m_, grid_);
  const double h = bandwidth_m_;
  // Weight of bin node k (at k * delta) for cell i: the truncated reflected 1-D kernel.
  const auto build = [&](int n_cells, double d_cell, int n_nodes, double extent,
                         std::vector<int>& lo, std::vector<int>& len, std::vector<double>& w,
                         std::vector<int>& off) {
    const double delta = d_cell / options_.bin_refinement;
    lo.assign(static_cast<std::size_t>(n_cells), 0);
    len.assign(static_cast<std::size_t>(n_cells), 0);
    off.assign(static_cast<std::size_t>(n_cells), 0);
    w.clear();
    for (int i = 0; i < n_cells; ++i) {
      const double c = (i + 0.5) * d_cell;
      const int k0 = std::max(0, static_cast<int>(std::ceil((c - reach_m) / delta)));
      const int k1 = std::min(n_nodes - 1, static_cast<int>(std::floor((c + reach_m) / delta)));
      lo[i] = k0;
      len[i] = k1 - k0 + 1;
      off[i] = static_cast<int>(w.size());
      for (int k = k0; k <= k1; ++k) {
        const double b = k * delta;
        double sum = 0.0;
        for (const double image : {b, -b, 2.0 * extent - b}) {
          const double u = (c - image) / h;
          if (std::abs(c - image) <= reach_m) sum += std::exp(-0.5 * u * u);
        }
        w.push_back(sum);
      }
    }
  };
  build(grid_.nx, grid_.dx(), nbx_, grid_.width_m, band_x_lo_, band_x_len_, kernel_x_, kernel_x_off_);
  build(grid_.ny, grid_.dy(), nby_, grid_.height_m, band_y_lo_, band_y_len_, kernel_y_, kernel_y_off_);
}

KdeMethod KernelDensityEstimator::methodFor(Eigen::Index n) const {
  if (options_.method != KdeMethod::Auto) return options_.method;
  if (binnedRelativeErrorBound() > kKdeAutoBinnedMaxError) return KdeMethod::Truncated;
  const double nd = static_cast<double>(n);
  return nd * kBinnedCostPerRobot + binned_fixed_cost_ < nd * truncated_cost_per_robot_
             ? KdeMethod::Binned
             : KdeMethod::Truncated;
}

double KernelDensityEstimator::binnedRelativeErrorBound() const { return binned_bound_; }

double KernelDensityEstimator::computeBinnedBound() const {
  const double h = bandwidth_m_;
  const double dbx = grid_.dx() / options_.bin_refinement;
  const double dby = grid_.dy() / options_.bin_refinement;
  const double d_bw = std::sqrt(dbx * dbx + dby * dby) / h;  // bin diagonal, in bandwidths
  const double cached_a = binningEnvelopeConstant(d_bw);
  // grid max vs continuous sup of the estimate (exact for one cluster at a cell corner)
  const double rho = std::exp((grid_.dx() * grid_.dx() + grid_.dy() * grid_.dy()) / (8.0 * h * h));
  return (dbx * dbx + dby * dby) / (8.0 * h * h) * cached_a * 2.0 * rho + kKdeRelativeErrorBound;
}

void KernelDensityEstimator::estimate(const PointArray& positions_m, GridField& density_out,
                                      const std::vector<unsigned char>* active) {
  const Eigen::Index n = positions_m.rows();
  if (n > max_robots_)
    throw ContractError("KDE: " + std::to_string(n) + " robots, but the estimator was built for " +
                     std::to_string(max_robots_));
  if (active != nullptr && static_cast<Eigen::Index>(active->size()) != n)
    throw ContractError("KDE: active mask has " + std::to_string(active->size()) +
                     " entries for " + std::to_string(n) + " robots");
  if (density_out.rows() != grid_.ny || density_out.cols() != grid_.nx)
    density_out.resize(grid_.ny, grid_.nx);  // first call only

  Eigen::Index counted = 0;
  last_method_ = methodFor(n);
  binned_last_ = false;
  if (last_method_ == KdeMethod::Binned)
    estimateBinned(positions_m, density_out, active, counted);
  else
    estimateTruncated(positions_m, density_out, active, counted);
  last_counted_ = counted;
  binned_last_ = last_method_ == KdeMethod::Binned;
  normalise(counted, density_out);
}

void KernelDensityEstimator::normalise(Eigen::Index counted, GridField& density_out) {
  if (counted == 0) {
    density_out.setConstant(1.0 / (grid_.width_m * grid_.height_m));
    return;
  }
  density_out *= 1.0 / (2.0 * std::numbers::pi * static_cast<double>(counted) * bandwidth_m_ *
                        bandwidth_m_);
  applyPositiveFloor(grid_, density_out);
}

bool KernelDensityEstimator::canEstimateFromBinsOf(const KernelDensityEstimator& source) const {
  const Grid& g = source.grid_;
  return &source != this && source.binned_last_ && !kernel_x_.empty() && g.nx == grid_.nx && g.ny == grid_.ny &&
         g.width_m == grid_.width_m && g.height_m == grid_.height_m &&
         source.options_.bin_refinement % options_.bin_refinement == 0 && source.last_counted_ <= max_robots_ &&
         methodFor(source.last_counted_) == KdeMethod::Binned;
}

void KernelDensityEstimator::estimateFromBinsOf(const KernelDensityEstimator& source, GridField& density_out) {
  if (!canEstimateFromBinsOf(source))
    throw ContractError("KDE: estimateFromBinsOf a source whose last estimate is not binned on a compatible lattice");
  if (density_out.rows() != grid_.ny || density_out.cols() != grid_.nx)
    density_out.resize(grid_.ny, grid_.nx);  // first call only
  // Fine node j = f J + m goes (1 - m / f) to coarse node J and m / f to J + 1, along each axis: x
  // into a coarse row (row scratch), that row then into coarse rows J and J + 1. Chunks of coarse
  // rows each take the fine rows that reach them, in order: every sum is the serial one.
  const int f = source.options_.bin_refinement / options_.bin_refinement;
  const int fine_nx = source.nbx_, fine_ny = source.nby_;
  const double* fine = source.bins_.data();
  double* const coarse = bins_.data();
  const double inv_f = 1.0 / f;
  const int row_chunks = (nby_ + 31) / 32;
  defaultThreadPool().run(row_chunks, [&](int rc) {
    const int J0 = rc * 32, J1 = std::min(nby_, J0 + 32);
    std::fill(coarse + static_cast<std::size_t>(J0) * nbx_, coarse + static_cast<std::size_t>(J1) * nbx_, 0.0);
    double* const row = row_scratch_.data() + static_cast<std::size_t>(rc) * nbx_;
    for (int j = std::max(0, f * (J0 - 1) + 1); j < std::min(fine_ny, f * (J1 - 1) + f); ++j) {
      std::fill(row, row + nbx_, 0.0);
      const double* src = fine + static_cast<std::size_t>(j) * fine_nx;
      for (int i = 0, I = 0, m = 0; i < fine_nx; ++i) {
        if (m == 0) {
          row[I] += src[i];
        } else {
          const double t = m * inv_f;
          row[I] += (1.0 - t) * src[i];
          row[I + 1] += t * src[i];
        }
        if (++m == f) m = 0, ++I;
      }
      const int J = j / f, m = j % f;
      const double t = m * inv_f;
      if (J >= J0 && J < J1) {
        double* const lo = coarse + static_cast<std::size_t>(J) * nbx_;
        if (m == 0)
          for (int I = 0; I < nbx_; ++I) lo[I] += row[I];
        else
          for (int I = 0; I < nbx_; ++I) lo[I] += (1.0 - t) * row[I];
      }
      if (m != 0 && J + 1 >= J0 && J + 1 < J1) {
        double* const hi = coarse + static_cast<std::size_t>(J + 1) * nbx_;
        for (int I = 0; I < nbx_; ++I) hi[I] += t * row[I];
      }
    }
  });
  last_method_ = KdeMethod::Binned;
  binned_last_ = false;
  last_counted_ = source.last_counted_;
  convolveBins(density_out);
  binned_last_ = true;
  normalise(last_counted_, density_out);
}

void KernelDensityEstimator::estimateTruncated(const PointArray& positions_m,
                                               GridField& density_out,
                                               const std::vector<unsigned char>* active,
                                               Eigen::Index& counted) {
  if (block_wx_.empty())
    throw ContractError("KDE: truncated estimate on an estimator whose scratch was not built for it");
  const Eigen::Index n = positions_m.rows();
  const int chunks = chunkCount(n, kTruncatedRobotsPerChunk, kTruncatedMaxChunks);
  const double reach_m = kernelReach(bandwidth_m_, grid_);
  const AxisKernel axis_x{grid_.dx(), grid_.width_m, bandwidth_m_, reach_m, grid_.nx, grid_.dx() / bandwidth_m_,
                          run_factors_x_.data()};
  const AxisKernel axis_y{grid_.dy(), grid_.height_m, bandwidth_m_, reach_m, grid_.ny, grid_.dy() / bandwidth_m_,
                          run_factors_y_.data()};
  const bool padded = nx_pad_ != grid_.nx || ny_pad_ != grid_.ny;
  const std::size_t padded_cells = static_cast<std::size_t>(nx_pad_) * ny_pad_;
  const auto partial = [&](int c) {
    if (!padded && c == 0) return density_out.data();
    return partial_grids_.data() + static_cast<std::size_t>(c - (padded ? 0 : 1)) * padded_cells;
  };
  const PhaseStopCheck stop("the density estimate");
  std::atomic<bool> abandoned{false};
  const auto chunk = [&](int c) {
    const Eigen::Index begin = n * c / chunks, end = n * (c + 1) / chunks;
    double* const out = partial(c);
    std::fill(out, out + padded_cells, 0.0);
    double* const bx = block_x_.data() + static_cast<std::size_t>(c) * 2 * kBlockRobots;
    double* const by = bx + kBlockRobots;
    double* const wx = block_wx_.data() + static_cast<std::size_t>(c) * kBlockRobots * nx_pad_;
    double* const wy = block_wy_.data() + static_cast<std::size_t>(c) * kBlockRobots * ny_pad_;
    double* const run_x = run_scratch_.data() + static_cast<std::size_t>(c) * kKernelLanes * (run_x_ + run_y_);
    double* const run_y = run_x + static_cast<std::size_t>(kKernelLanes) * run_x_;
    std::uint64_t* const set_x = tile_sets_.data() + static_cast<std::size_t>(c) * (tiles_x_ + tiles_y_);
    std::uint64_t* const set_y = set_x + tiles_x_;
    int in_block = 0;
    // The block's weights (each robot joins the sets of the tiles its window reaches), then every
    // tile sums the robots in both its row's and its column's set.
    const auto flushBlock = [&] {
      std::fill(set_x, set_x + tiles_x_ + tiles_y_, 0);
      for (int j0 = 0; j0 < in_block; j0 += kKernelLanes) {
        const int count = std::min(kKernelLanes, in_block - j0);
        int tx0[kKernelLanes], tx1[kKernelLanes], ty0[kKernelLanes], ty1[kKernelLanes];
        fillReflectedWeights(axis_x, count, bx + j0, wx + static_cast<std::size_t>(j0) * nx_pad_, nx_pad_, kTileCols,
                             run_x, run_x_, tx0, tx1);
        fillReflectedWeights(axis_y, count, by + j0, wy + static_cast<std::size_t>(j0) * ny_pad_, ny_pad_, kTileRows,
                             run_y, run_y_, ty0, ty1);
        for (int q = 0; q < count; ++q) {
          const std::uint64_t bit = std::uint64_t{1} << (j0 + q);
          for (int t = tx0[q]; t <= tx1[q]; ++t) set_x[t] |= bit;
          for (int t = ty0[q]; t <= ty1[q]; ++t) set_y[t] |= bit;
        }
      }
      for (int ty = 0; ty < tiles_y_; ++ty) {
        if (set_y[ty] == 0) continue;
        for (int tx = 0; tx < tiles_x_; ++tx) {
          const std::uint64_t robots = set_y[ty] & set_x[tx];
          if (robots == 0) continue;
          accumulateTile(wy + ty * kTileRows, ny_pad_, wx + tx * kTileCols, nx_pad_, robots,
                         out + static_cast<std::size_t>(ty) * kTileRows * nx_pad_ + tx * kTileCols, nx_pad_);
        }
      }
      in_block = 0;
    };
    Eigen::Index here = 0;
    for (Eigen::Index i = begin; i < end; ++i) {
      // A wide kernel over a million robots takes seconds: an interrupt abandons the estimate.
      if (((i - begin) & 4095) == 4095 && stop.due()) {
        abandoned.store(true, std::memory_order_relaxed);
        return;
      }
      if (active != nullptr && (*active)[static_cast<std::size_t>(i)] == 0) continue;
      ++here;
      bx[in_block] = clampToArena(positions_m(i, 0), grid_.width_m, i);
      by[in_block] = clampToArena(positions_m(i, 1), grid_.height_m, i);
      if (++in_block == kBlockRobots) flushBlock();
    }
    if (in_block > 0) flushBlock();
    chunk_counts_[static_cast<std::size_t>(c)] = here;
  };
  ThreadPool& pool = defaultThreadPool();
  pool.run(chunks, chunk);
  if (abandoned.load()) throwIfStopRequested(stop.phase());
  for (int c = 0; c < chunks; ++c) counted += chunk_counts_[static_cast<std::size_t>(c)];
  if (chunks == 1 && !padded) return;
  // Fixed-order reduction into the result: every cell sums chunk 0, 1, 2, ... whatever thread runs
  // it. Small grids stay on this thread: waking the pool again costs more than the adds.
  const int row_chunks = (grid_.ny + kRowsPerChunk - 1) / kRowsPerChunk;
  const bool small = static_cast<long long>(padded_cells) * chunks < 65536;
  const auto reduce_rows = [&](int rc) {
    const int r0 = rc * kRowsPerChunk, r1 = std::min(grid_.ny, r0 + kRowsPerChunk);
    double* const result = density_out.data();
    for (int iy = r0; iy < r1; ++iy) {
      double* const dst = result + static_cast<std::size_t>(iy) * grid_.nx;
      if (padded) std::copy_n(partial(0) + static_cast<std::size_t>(iy) * nx_pad_, grid_.nx, dst);
      for (int c = 1; c < chunks; ++c) {
        const double* src = partial(c) + static_cast<std::size_t>(iy) * nx_pad_;
        for (int ix = 0; ix < grid_.nx; ++ix) dst[ix] += src[ix];
      }
    }
  };
  if (small) {
    for (int rc = 0; rc < row_chunks; ++rc) reduce_rows(rc);
  } else {
    pool.run(row_chunks, reduce_rows);
  }
}

void KernelDensityEstimator::estimateBinned(const PointArray& positions_m, GridField& density_out,
                                            const std::vector<unsigned char>* active,
                                            Eigen::Index& counted) {
  if (kernel_x_.empty())
    throw ContractError("KDE: binned estimate on an estimator whose scratch was not built for it");
  const Eigen::Index n = positions_m.rows();
  const int chunks = chunkCount(n, kBinnedRobotsPerChunk, kBinnedMaxChunks);
  const std::size_t nodes = static_cast<std::size_t>(nbx_) * nby_;
  const double inv_dbx = options_.bin_refinement / grid_.dx();
  const double inv_dby = options_.bin_refinement / grid_.dy();
  const int kx_max = nbx_ - 2, ky_max = nby_ - 2;
  ThreadPool& pool = defaultThreadPool();
  // 1. Cloud-in-cell binning, one bin grid per chunk.
  pool.run(chunks, [&](int c) {
    const Eigen::Index begin = n * c / chunks, end = n * (c + 1) / chunks;
    double* const b = bins_.data() + static_cast<std::size_t>(c) * nodes;
    std::fill(b, b + nodes, 0.0);
    Eigen::Index here = 0;
    for (Eigen::Index i = begin; i < end; ++i) {
      if (active != nullptr && (*active)[static_cast<std::size_t>(i)] == 0) continue;
      ++here;
      const double tx = clampToArena(positions_m(i, 0), grid_.width_m, i) * inv_dbx;
      const double ty = clampToArena(positions_m(i, 1), grid_.height_m, i) * inv_dby;
      const int kx = std::min(static_cast<int>(tx), kx_max);
      const int ky = std::min(static_cast<int>(ty), ky_max);
      const double fx = tx - kx, fy = ty - ky;
      double* const p = b + static_cast<std::size_t>(ky) * nbx_ + kx;
      p[0] += (1.0 - fx) * (1.0 - fy);
      p[1] += fx * (1.0 - fy);
      p[nbx_] += (1.0 - fx) * fy;
      p[nbx_ + 1] += fx * fy;
    }
    chunk_counts_[static_cast<std::size_t>(c)] = here;
  });
  for (int c = 0; c < chunks; ++c) counted += chunk_counts_[static_cast<std::size_t>(c)];
  // 2. Fixed-order reduction of the chunk grids into grid 0, by node rows.
  if (chunks > 1) {
    const int row_chunks = (nby_ + 31) / 32;
    pool.run(row_chunks, [&](int rc) {
      const std::size_t k0 = static_cast<std::size_t>(rc) * 32 * nbx_;
      const std::size_t k1 = std::min(nodes, k0 + static_cast<std::size_t>(32) * nbx_);
      double* const dst = bins_.data();
      for (int c = 1; c < chunks; ++c) {
        const double* src = bins_.data() + static_cast<std::size_t>(c) * nodes;
        for (std::size_t k = k0; k < k1; ++k) dst[k] += src[k];
      }
    });
  }
  convolveBins(density_out);
}

void KernelDensityEstimator::convolveBins(GridField& density_out) {
  // Separable banded convolution, each output row independently: y pass into the row's scratch
  // (length nbx), then x pass into the cells.
  ThreadPool& pool = defaultThreadPool();
  const int row_chunks = (grid_.ny + kRowsPerChunk - 1) / kRowsPerChunk;
  const PhaseStopCheck stop("the density estimate");
  std::atomic<bool> abandoned{false};
  pool.run(row_chunks, [&](int rc) {
    const int r0 = rc * kRowsPerChunk, r1 = std::min(grid_.ny, r0 + kRowsPerChunk);
    if (stop.due()) {  // a fine grid with a wide kernel takes seconds
      abandoned.store(true, std::memory_order_relaxed);
      return;
    }
    for (int iy = r0; iy < r1; ++iy) {
      double* __restrict__ t = row_scratch_.data() + static_cast<std::size_t>(iy) * nbx_;
      std::fill(t, t + nbx_, 0.0);
      const double* wy = kernel_y_.data() + kernel_y_off_[static_cast<std::size_t>(iy)];
      const int lo = band_y_lo_[static_cast<std::size_t>(iy)];
      const int len = band_y_len_[static_cast<std::size_t>(iy)];
      for (int k = 0; k < len; ++k)  // t += wy[k] * (node row lo + k), the AVX2-cloned kernel
        addOuterProduct(wy + k, 1, bins_.data() + static_cast<std::size_t>(lo + k) * nbx_, nbx_, t, 0);
      double* const out = density_out.data() + static_cast<Eigen::Index>(iy) * grid_.nx;
      const auto dot = [&](int ix) {
        const double* wx = kernel_x_.data() + kernel_x_off_[static_cast<std::size_t>(ix)];
        const double* tt = t + band_x_lo_[static_cast<std::size_t>(ix)];
        const int lx = band_x_len_[static_cast<std::size_t>(ix)];
        double sum = 0.0;
        for (int k = 0; k < lx; ++k) sum += wx[k] * tt[k];
        return sum;
      };
      // Four cells at a time: each sum keeps its own order (bitwise the one-at-a-time result),
      // but four independent chains hide the add latency that bound this pass.
      int ix = 0;
      for (; ix + 4 <= grid_.nx; ix += 4) {
        const int lx = band_x_len_[static_cast<std::size_t>(ix)];
        bool same_len = true;
        for (int q = 1; q < 4; ++q) same_len &= band_x_len_[static_cast<std::size_t>(ix + q)] == lx;
        if (!same_len) {
          for (int q = 0; q < 4; ++q) out[ix + q] = dot(ix + q);
          continue;
        }
        const double* w[4];
        const double* tt[4];
        for (int q = 0; q < 4; ++q) {
          w[q] = kernel_x_.data() + kernel_x_off_[static_cast<std::size_t>(ix + q)];
          tt[q] = t + band_x_lo_[static_cast<std::size_t>(ix + q)];
        }
        double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
        for (int k = 0; k < lx; ++k) {
          s0 += w[0][k] * tt[0][k];
          s1 += w[1][k] * tt[1][k];
          s2 += w[2][k] * tt[2][k];
          s3 += w[3][k] * tt[3][k];
        }
        out[ix] = s0;
        out[ix + 1] = s1;
        out[ix + 2] = s2;
        out[ix + 3] = s3;
      }
      for (; ix < grid_.nx; ++ix) out[ix] = dot(ix);
    }
  });
  if (abandoned.load()) throwIfStopRequested(stop.phase());
}

}  // namespace swarm::control

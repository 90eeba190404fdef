// Gaussian kernel density estimate on a grid, with reflection at the arena walls so that the
// estimate integrates to 1 over the arena and is not biased low along the edges.
#pragma once

#include <swarm/common/types.hpp>
#include <swarm/control/grid.hpp>

#include <cstdint>
#include <vector>

namespace swarm::control {

// Both estimators: positions are clamped to the arena (a robot a hair outside a wall counts at
// the wall; a non-finite position throws InputError), density_out is resized to ny x nx (so it
// allocates only on the first call), no robots gives the uniform density 1/area, and a cell
// that underflows is lifted to 1e-12/area so the result is always finite and > 0.

// Reference: every (robot, cell, image) pair evaluated directly. O(N * nx * ny). For tests.
void estimateDensityExact(const Grid& grid, double bandwidth_m, const PointArray& positions_m,
                          GridField& density_out);

// How KernelDensityEstimator evaluates the sum (docs/performance.md).
enum class KdeMethod {
  // Truncated for small N, binned where the cost model says binning is cheaper (N above a few
  // thousand on the paper's grid) and its error bound is at most kKdeAutoBinnedMaxError.
  Auto,
  // Per robot: separable 1-D reflected kernels truncated at 6 h, their outer products summed into
  // the grid in register tiles of 4 x 8 cells, blocks of 64 robots at a time.
  // Relative error < kKdeRelativeErrorBound. Cost ~ N * (12 h / dx) * (12 h / dy).
  Truncated,
  // Linear (cloud-in-cell) binning of the robots onto nodes `bin_refinement` times finer than
  // the cells (walls included), then the exact reflected truncated kernel applied to the bins by
  // two direct separable passes. Relative error < binnedRelativeErrorBound(). Cost ~ 4 N plus a
  // fixed convolution independent of N.
  Binned,
};

struct KdeOptions {
  KdeMethod method = KdeMethod::Auto;
  int bin_refinement = 4;  // bin nodes per cell per axis, >= 1
  // Threads come from swarm::defaultThreadPool() (SWARM_THREADS). The work is cut into chunks
  // fixed by N alone and reduced in chunk order: the result is identical for any thread count.
  // For N <= 512 (truncated) there is a single chunk, so the result is bitwise that of the
  // original serial loop.
};

// Fast estimate: by default (Auto) truncated separable weights for small N (relative error
// against estimateDensityExact below kKdeRelativeErrorBound) and binning for large N (below
// binnedRelativeErrorBound()). Holds its scratch buffers; estimate() allocates nothing once
// constructed.
class KernelDensityEstimator {
 public:
  KernelDensityEstimator(const Grid& grid, double bandwidth_m, int max_robots,
                         KdeOptions options = {});

  // active (optional, size N, nonzero = counted) lets failed robots vanish from the estimate;
  // N in the normalisation counts active robots only. Throws InputError if N > max_robots.
  void estimate(const PointArray& positions_m, GridField& density_out,
                const std::vector<unsigned char>* active = nullptr);

  const Grid& grid() const { return grid_; }
  double bandwidth() const { return bandwidth_m_; }
  int maxRobots() const { return max_robots_; }
  const KdeOptions& options() const { return options_; }

  // The method estimate() uses for n robots (Truncated or Binned, never Auto).
  KdeMethod methodFor(Eigen::Index n) const;
  // The method of the last estimate() call (Truncated before the first).
  KdeMethod lastMethod() const { return last_method_; }
  // Proven bound on max|binned - exact| / max|exact| for this grid, bandwidth and refinement.
  double binnedRelativeErrorBound() const;
  // Robots counted by the last estimate() (0 before the first).
  Eigen::Index lastCounted() const { return last_counted_; }

  // Whether estimateFromBinsOf(source) stands for estimate() of the robots source counted last:
  // source's last estimate was binned on this grid, at a bin refinement that is a multiple of this
  // one's, and this estimator would bin that many robots too.
  bool canEstimateFromBinsOf(const KernelDensityEstimator& source) const;
  // The estimate of the robots source's last estimate() counted, from its bins, without a pass over
  // the robots: each of its nodes is split linearly between the coarser nodes around it, which is
  // linear binning at those nodes (exact up to rounding, as both are linear in the position within a
  // coarse bin). Throws ContractError unless canEstimateFromBinsOf(source). Allocates nothing.
  void estimateFromBinsOf(const KernelDensityEstimator& source, GridField& density_out);

 private:
  void estimateTruncated(const PointArray& positions_m, GridField& density_out,
                         const std::vector<unsigned char>* active, Eigen::Index& counted);
  void estimateBinned(const PointArray& positions_m, GridField& density_out,
                      const std::vector<unsigned char>* active, Eigen::Index& counted);
  void convolveBins(GridField& density_out);  // bins_ (grid 0) -> unnormalised estimate
  void normalise(Eigen::Index counted, GridField& density_out);
  void buildBinnedKernels();
  double computeBinnedBound() const;

  Grid grid_;
  double bandwidth_m_;
  int max_robots_ = 0;
  KdeOptions options_;
  KdeMethod last_method_ = KdeMethod::Truncated;
  Eigen::Index last_counted_ = 0;
  bool binned_last_ = false;  // the last estimate completed binned: bins_ (grid 0) hold its robots
  // Truncated, per chunk: a block of 64 robots' clamped positions and their 1-D weights padded to
  // whole register tiles (rows of nx_pad_ and of ny_pad_), the block's robots reaching each tile
  // column and tile row (bit sets), and a partial grid of ny_pad_ x nx_pad_ (chunk 0 sums into the
  // result itself when the grid needs no padding).
  int truncated_chunks_ = 1;
  int nx_pad_ = 0, ny_pad_ = 0, tiles_x_ = 0, tiles_y_ = 0;
  std::vector<double> block_x_, block_wx_, block_wy_;
  // Per axis, the longest 1-D run (a multiple of 8) and its factors exp(-(m d)^2 / 2); per chunk,
  // four runs of scratch per axis.
  int run_x_ = 0, run_y_ = 0;
  std::vector<double> run_factors_x_, run_factors_y_, run_scratch_;
  std::vector<std::uint64_t> tile_sets_;
  std::vector<double> partial_grids_;
  std::vector<Eigen::Index> chunk_counts_;
  // Binned: bin nodes (nbx x nby), per-chunk bin grids, banded node->cell kernels per axis.
  int nbx_ = 0, nby_ = 0;
  int binned_chunks_ = 1;
  std::vector<double> bins_;          // binned_chunks_ grids of nby_ x nbx_
  std::vector<double> row_scratch_;   // per output row: nbx_ (y pass result), ny rows
  std::vector<int> band_x_lo_, band_x_len_, band_y_lo_, band_y_len_;
  std::vector<double> kernel_x_, kernel_y_;  // band weights, cell-major, offsets below
  std::vector<int> kernel_x_off_, kernel_y_off_;
  double truncated_cost_per_robot_ = 0.0;
  double binned_fixed_cost_ = 0.0;
  double binned_bound_ = 0.0;
};

// Auto uses binning only if its bound is at most this (else truncated whatever N): well below the
// estimate's own sampling noise where binning pays (N >= 10^4: relative std 1/sqrt(4 pi N h^2 p) of
// a few %), and the measured error is ~10x below the bound (docs/performance.md).
inline constexpr double kKdeAutoBinnedMaxError = 2e-2;

// Documented bound on max|fast - exact| / max|exact|.
inline constexpr double kKdeRelativeErrorBound = 1e-6;

}  // namespace swarm::control

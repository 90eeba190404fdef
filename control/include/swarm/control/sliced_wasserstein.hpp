// Sliced 2-Wasserstein distance between a swarm (N equally weighted points) and a density on the
// grid: an optimal-transport measure of "how far is the mass from where it should be" that does
// not depend on any estimator's bandwidth (docs/usage.md, "Metrics that do not depend on the estimator").
//
//   SW2(mu, nu)^2 = (1/K) sum_k W2(P_k mu, P_k nu)^2,  P_k x = x . (cos th_k, sin th_k),
//   th_k = (k + 1/2) pi / K,
//
// where each W2 is the exact 1-D quantile transport between the two projections. The target is the
// grid density itself (piecewise constant, each cell uniform over its rectangle); its projection
// onto a direction is a sum of trapezoids whose CDF is computed exactly at the nodes of fine 1-D
// bins (width min(dx, dy) / bins_per_cell). The points' projections are counted in the same bins
// and spread uniformly inside each, which costs O(N) per direction (no sort) and changes the
// distance by at most one bin width. Between the nodes both CDFs are linear, so the 1-D transport
// of the two binned measures is integrated exactly.
//
// For N much larger than the grid (method Cells, which Auto picks from two points per sub-cell),
// the points are counted instead in sub-cells (bins_per_cell per cell and axis) and each sub-cell's
// count is spread uniformly over it, as the target's cells are: its projection is the same trapezoid
// for every sub-cell, put at the sub-cell's projected corner rounded to a quarter bin. That costs
// one count per point plus one per sub-cell and direction, instead of one per point and direction.
// It moves each point's projected mass by at most a_x |cos th| + a_y sin th + w / 8 (a_x, a_y the
// sub-cell's sides, w the bin width) before the same binning, so it differs from Points on the same
// points by at most cellsBound_m() (about 2.5 w on square cells); in the tests, by 1.5% of w at most.
//
// For a translation (or any isotropic change), SW2 = W2 / sqrt(2): the mean of (u . z)^2 over the
// directions is |z|^2 / 2. SW2 <= W2 / sqrt(2) in general.
#pragma once

#include <swarm/common/types.hpp>
#include <swarm/control/grid.hpp>

#include <string>
#include <vector>

namespace swarm::control {

enum class SlicedMethod {
  Auto,    // Cells from kSlicedCellsPointsPerSubcell points per sub-cell (then cheaper), else Points
  Points,  // every point's projection counted in its bin
  Cells,   // points counted in sub-cells, each spread uniformly over its sub-cell (above)
};

struct SlicedWassersteinOptions {
  int directions = 16;     // K in [2, 180]; directions avoid the axes (th_k = (k + 1/2) pi / K)
  int bins_per_cell = 4;   // bin width = min(dx, dy) / bins_per_cell, in [1, 64]; also sub-cells per cell and axis
  SlicedMethod method = SlicedMethod::Auto;
};

// Auto counts in sub-cells from this many points per sub-cell: a sub-cell costs about what a point
// costs (one count per direction) and a point one count more, so Cells is then clearly cheaper.
inline constexpr double kSlicedCellsPointsPerSubcell = 2.0;

class SlicedWasserstein {
 public:
  static constexpr int kMaxDirections = 180;

  // Sizes every buffer for up to max_points points. Throws ContractError for options out of range,
  // and the InputError of checkSizes.
  SlicedWasserstein(const Grid& grid, int max_points, SlicedWassersteinOptions options = {});

  // Throws InputError (requireDerivedSize, naming `cause`) if an array for up to max_points points
  // would be too large: bins of width min(dx, dy) / bins_per_cell cover each direction's projection of
  // the arena, so cells of very unequal sides (an arena far longer than wide) need many. Builds nothing.
  static void checkSizes(const Grid& grid, int max_points, const SlicedWassersteinOptions& options,
                         const std::string& cause);

  // The target density (ny x nx, >= 0, positive mass; normalised here). Throws InputError for a
  // negative or non-finite cell or zero mass. O(K (4 nx ny + bins)); allocates nothing.
  void setTarget(const GridField& density);

  // SW2 in metres between the points (N x 2, N in [1, max_points]) and the target. Points outside
  // the arena count at its edge. Allocates nothing; parallel over fixed chunks of points with
  // integer counts, so the result does not depend on the thread count.
  double distance(const PointArray& points_m);

  // The method distance() uses for n points (Points or Cells, never Auto), and that of the last call.
  SlicedMethod methodFor(Eigen::Index n) const;
  SlicedMethod lastMethod() const { return last_method_; }
  // Bound on |distance by Cells - distance by Points| for the same points (m): the largest
  // a_x |cos th_k| + a_y sin th_k + w / 8 over the directions, plus one bin width.
  double cellsBound_m() const { return cells_bound_m_; }

  // After a distance() by Cells: the points counted in each sub-cell (row-major, bins_per_cell per
  // cell and axis; when that is a power of two, x / (dx / bins_per_cell) truncates to the cell that
  // x / dx does, so the counts nest exactly in TargetRegion's cells).
  const int* subcellCounts() const { return cell_counts_.data(); }
  int subcellsPerCell() const { return options_.bins_per_cell; }

  // W2 (m) along direction k of the last distance() call.
  double directionalDistance(int k) const { return directional_[static_cast<std::size_t>(k)]; }
  double directionAngle(int k) const;  // th_k (rad)
  int directions() const { return options_.directions; }
  double binWidth() const { return bin_m_; }

  // The 1-D W2 between two measures on the same nodes 0, w, 2w, ... given by their CDFs at the
  // nodes (nondecreasing from 0 to 1, linear in between): exact. Exposed for tests.
  static double transport1d(const double* cdf_a, const double* cdf_b, int bins, double bin_m);

 private:
  void countProjections(const double* points, Eigen::Index n, int* counts) const;  // adds to counts
  void pointCdfs(const PointArray& points_m);  // point_cdf_ by Points
  void cellCdfs(const PointArray& points_m);   // point_cdf_ by Cells
  void buildCells();

  Grid grid_;
  SlicedWassersteinOptions options_;
  double bin_m_ = 0.0;
  int max_points_ = 0;
  std::vector<double> cos_, sin_, origin_m_;  // per direction: unit vector, projection of the range start
  std::vector<int> bins_, offset_;            // per direction: bin count, offset into the flat arrays
  int total_bins_ = 0;
  std::vector<double> target_cdf_;            // per direction: bins + 1 nodes (offset_[k] + k)
  std::vector<double> point_cdf_;             // the same layout, for the points
  std::vector<double> spline_;                // 3 running sums per bin (target CDF scratch)
  int chunks_ = 1;
  std::vector<int> counts_;                   // chunks x total_bins
  std::vector<double> directional_;
  SlicedMethod last_method_ = SlicedMethod::Points;
  // Cells: sub-cells, their counts (per chunk of points), the counts at each direction's fine nodes
  // (a quarter bin apart; per chunk of sub-cell rows) and the sub-cell trapezoid's CDF at those nodes.
  int sub_nx_ = 0, sub_ny_ = 0;
  double cells_bound_m_ = 0.0;
  std::vector<int> cell_counts_;
  std::vector<int> fine_offset_, fine_nodes_;  // per direction
  int total_fine_ = 0;
  std::vector<int> fine_counts_;
  std::vector<double> spread_cdf_;         // per direction: the trapezoid's CDF at fine offsets 0 .. taps - 1
  std::vector<int> spread_offset_, spread_taps_;  // per direction: where its values start, how many (then 1)
  std::vector<long long> prefix_;   // per direction: prefix sums over its fine nodes (nodes + 1)
};

}  // namespace swarm::control

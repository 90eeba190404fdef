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
// For a translation (or any isotropic change), SW2 = W2 / sqrt(2): the mean of (u . z)^2 over the
// directions is |z|^2 / 2. SW2 <= W2 / sqrt(2) in general.
#pragma once

#include <swarm/common/types.hpp>
#include <swarm/control/grid.hpp>

#include <vector>

namespace swarm::control {

struct SlicedWassersteinOptions {
  int directions = 16;     // K in [2, 180]; directions avoid the axes (th_k = (k + 1/2) pi / K)
  int bins_per_cell = 4;   // bin width = min(dx, dy) / bins_per_cell, in [1, 64]
};

class SlicedWasserstein {
 public:
  static constexpr int kMaxDirections = 180;

  // Sizes every buffer for up to max_points points. Throws ContractError for options out of range.
  SlicedWasserstein(const Grid& grid, int max_points, SlicedWassersteinOptions options = {});

  // The target density (ny x nx, >= 0, positive mass; normalised here). Throws InputError for a
  // negative or non-finite cell or zero mass. O(K (4 nx ny + bins)); allocates nothing.
  void setTarget(const GridField& density);

  // SW2 in metres between the points (N x 2, N in [1, max_points]) and the target. Points outside
  // the arena count at its edge. Allocates nothing; parallel over fixed chunks of points with
  // integer counts, so the result does not depend on the thread count.
  double distance(const PointArray& points_m);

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
};

}  // namespace swarm::control

// Gaussian kernel density estimate on a grid, with reflection at the arena walls so that the
// estimate integrates to 1 over the arena and is not biased low along the edges.
#pragma once

#include <swarm/common/types.hpp>
#include <swarm/control/grid.hpp>

#include <vector>

namespace swarm::control {

// Both estimators: positions are clamped to the arena (a robot a hair outside a wall counts at
// the wall; a non-finite position throws InputError), density_out is resized to ny x nx (so it
// allocates only on the first call), no robots gives the uniform density 1/area, and a cell
// that underflows is lifted to 1e-12/area so the result is always finite and > 0.

// Reference: every (robot, cell, image) pair evaluated directly. O(N * nx * ny). For tests.
void estimateDensityExact(const Grid& grid, double bandwidth_m, const PointArray& positions_m,
                          GridField& density_out);

// Fast estimate: separable 1-D kernel weights truncated at 6 bandwidths, so the
// relative error against estimateDensityExact is below kKdeRelativeErrorBound.
// Holds its scratch buffers; estimate() allocates nothing once constructed.
class KernelDensityEstimator {
 public:
  KernelDensityEstimator(const Grid& grid, double bandwidth_m, int max_robots);

  // active (optional, size N, nonzero = counted) lets failed robots vanish from the estimate;
  // N in the normalisation counts active robots only. Throws InputError if N > max_robots.
  void estimate(const PointArray& positions_m, GridField& density_out,
                const std::vector<unsigned char>* active = nullptr);

  const Grid& grid() const { return grid_; }
  double bandwidth() const { return bandwidth_m_; }
  int maxRobots() const { return max_robots_; }

 private:
  Grid grid_;
  double bandwidth_m_;
  int max_robots_ = 0;
  // one robot's 1-D reflected kernel weights per axis (nx and ny entries)
  std::vector<double> scratch_x_;
  std::vector<double> scratch_y_;
};

// Documented bound on max|fast - exact| / max|exact|.
inline constexpr double kKdeRelativeErrorBound = 1e-6;

}  // namespace swarm::control

// Gaussian kernel density estimate on a grid, with reflection at the arena walls so that the
// estimate integrates to 1 over the arena and is not biased low along the edges.
#pragma once

#include <swarm/common/types.hpp>
#include <swarm/control/grid.hpp>

#include <vector>

namespace swarm::control {

// Reference: every (robot, cell, image) pair evaluated directly. O(N * nx * ny). For tests.
void estimateDensityExact(const Grid& grid, double bandwidth_m, const PointArray& positions_m,
                          GridField& density_out);

// Fast estimate: separable 1-D kernel weights truncated at `truncation` bandwidths, so the
// relative error against estimateDensityExact is below kKdeRelativeErrorBound.
// Holds its scratch buffers; estimate() allocates nothing once constructed.
class KernelDensityEstimator {
 public:
  KernelDensityEstimator(const Grid& grid, double bandwidth_m, int max_robots);

  // active (optional, size N, nonzero = counted) lets failed robots vanish from the estimate.
  void estimate(const PointArray& positions_m, GridField& density_out,
                const std::vector<unsigned char>* active = nullptr);

  const Grid& grid() const { return grid_; }
  double bandwidth() const { return bandwidth_m_; }

 private:
  Grid grid_;
  double bandwidth_m_;
  // implementation-defined scratch (weights per robot, row accumulators)
  std::vector<double> scratch_x_;
  std::vector<double> scratch_y_;
};

// Documented bound on max|fast - exact| / max|exact|.
inline constexpr double kKdeRelativeErrorBound = 1e-6;

}  // namespace swarm::control

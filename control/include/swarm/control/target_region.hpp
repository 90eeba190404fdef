// Where the target wants its mass: the level set {p* >= t} with the largest threshold t whose set
// holds at least a chosen fraction of p*'s mass (its highest-density region). The fraction of robots
// inside it, against the target mass it holds, shows mass in the wrong place that an L2 error hides
// (a flat image target: 48% of the robots on a bar that holds 68% of the target's mass).
//
// Cells whose value ties the threshold (within 1e-9 relative: plateaus of image targets, after
// smoothing, differ only by rounding) are all inside, so the region's mass may exceed the fraction;
// targetMass() reports what it holds.
#pragma once

#include <swarm/common/types.hpp>
#include <swarm/control/grid.hpp>
#include <swarm/control/target.hpp>

#include <vector>

namespace swarm::control {

class TargetRegion {
 public:
  // mass_fraction in (0, 1]. Throws ContractError otherwise.
  TargetRegion(const Grid& grid, double mass_fraction, int max_points);

  // Recomputes the region (sorts a copy of the cells: O(M log M), no allocation).
  void setTarget(const GridField& p_star);
  // Fraction of the points (N x 2, N <= max_points) whose cell is in the region; points outside the
  // arena count in the nearest cell. Parallel over fixed chunks with integer counts.
  double pointFraction(const PointArray& points_m);
  // The same fraction from n points already counted in sub-cells, per_cell per cell and axis,
  // row-major (SlicedWasserstein::subcellCounts): equal to pointFraction of those points when
  // per_cell is a power of two. O(sub-cells), no pass over the points.
  double fractionOfSubcellCounts(const int* counts, int per_cell, Eigen::Index n) const;

  double massFraction() const { return mass_fraction_; }
  double targetMass() const { return target_mass_; }          // p* mass inside the region
  double threshold_per_m2() const { return threshold_per_m2_; }
  double areaFraction() const { return area_fraction_; }      // of the arena
  const CellMask& cells() const { return cells_; }            // ny x nx, 1 inside

 private:
  Grid grid_;
  double mass_fraction_;
  int max_points_;
  CellMask cells_;
  std::vector<double> sorted_;
  std::vector<long long> chunk_counts_;
  double target_mass_ = 0.0, threshold_per_m2_ = 0.0, area_fraction_ = 0.0;
};

}  // namespace swarm::control

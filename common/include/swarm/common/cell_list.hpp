// Points binned into a grid of square cells over a bounded region by a counting sort, rebuilt in
// O(N), for "every point within r of p" queries in O(1) on average. Unlike SpatialHash (incremental,
// unbounded, chained), points of one cell are contiguous with their coordinates, which is what a
// query over a whole swarm wants: neighbour graphs, repulsion, overlaps. A query visits the 3 x 3
// cells around p in a fixed order and, inside a cell, points in index order: results do not depend
// on threads. forEachPairWithin visits every close pair once, by cells. Nothing allocates after construction.
#pragma once

#include <swarm/common/types.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

namespace swarm {

class CellList {
 public:
  // Queries reach up to min_cell_m; cells are larger where that would make more than ~4 cells a
  // point, also in a strip far longer than wide (at most 12 N + 1 cells in all: the count is bounded
  // by construction). Points outside [0, width] x [0, height] go to the border cells.
  CellList(double width_m, double height_m, double min_cell_m, int max_points) {
    if (!(width_m > 0.0 && height_m > 0.0 && std::isfinite(width_m * height_m)) || !(min_cell_m >= 0.0))
      throw ContractError("CellList: region " + std::to_string(width_m) + " x " + std::to_string(height_m) +
                          " m, cells of at least " + std::to_string(min_cell_m) + " m");
    const double points = 4.0 * std::max(1, max_points);
    const double floor_cell = std::max(std::sqrt(width_m * height_m / points), std::max(width_m, height_m) / points);
    cell_m_ = std::max(min_cell_m, floor_cell);
    nx_ = std::max(1, static_cast<int>(std::ceil(width_m / cell_m_)));
    ny_ = std::max(1, static_cast<int>(std::ceil(height_m / cell_m_)));
    start_.assign(static_cast<std::size_t>(nx_) * ny_ + 1, 0);
    cell_of_.resize(static_cast<std::size_t>(max_points));
    index_.resize(static_cast<std::size_t>(max_points));
    xy_.resize(2 * static_cast<std::size_t>(max_points));
  }

  double cellSize() const { return cell_m_; }
  int cellCount() const { return nx_ * ny_; }

  void build(const PointArray& positions_m) {
    const int n = static_cast<int>(positions_m.rows());
    std::fill(start_.begin(), start_.end(), 0);
    for (int i = 0; i < n; ++i) {
      const int c = cellOf(positions_m(i, 0), positions_m(i, 1));
      cell_of_[static_cast<std::size_t>(i)] = c;
      ++start_[static_cast<std::size_t>(c) + 1];
    }
    for (std::size_t c = 1; c < start_.size(); ++c) start_[c] += start_[c - 1];
    // Stable: inside a cell, points keep their index order.
    std::vector<int>& fill = cursor_;
    fill.assign(start_.begin(), start_.end() - 1);
    for (int i = 0; i < n; ++i) {
      const int slot = fill[static_cast<std::size_t>(cell_of_[static_cast<std::size_t>(i)])]++;
      index_[static_cast<std::size_t>(slot)] = i;
      xy_[2 * static_cast<std::size_t>(slot)] = positions_m(i, 0);
      xy_[2 * static_cast<std::size_t>(slot) + 1] = positions_m(i, 1);
    }
  }

  // visit(j, dx, dy, distance_squared) for every point j != self with |p_j - (x, y)| < radius_m
  // (radius_m <= cellSize()), each once; (dx, dy) = p_j - (x, y).
  template <class Visit>
  void forEachWithin(double x_m, double y_m, double radius_m, int self, Visit&& visit) const {
    const int cx = std::clamp(static_cast<int>(std::floor(x_m / cell_m_)), 0, nx_ - 1);
    const int cy = std::clamp(static_cast<int>(std::floor(y_m / cell_m_)), 0, ny_ - 1);
    const double r2 = radius_m * radius_m;
    for (int gy = std::max(0, cy - 1); gy <= std::min(ny_ - 1, cy + 1); ++gy)
      for (int gx = std::max(0, cx - 1); gx <= std::min(nx_ - 1, cx + 1); ++gx) {
        const int c = gy * nx_ + gx;
        for (int s = start_[static_cast<std::size_t>(c)]; s < start_[static_cast<std::size_t>(c) + 1]; ++s) {
          const double ex = xy_[2 * static_cast<std::size_t>(s)] - x_m, ey = xy_[2 * static_cast<std::size_t>(s) + 1] - y_m;
          const double d2 = ex * ex + ey * ey;
          const int j = index_[static_cast<std::size_t>(s)];
          if (d2 < r2 && j != self) visit(j, ex, ey, d2);
        }
      }
  }

  // visit(i, j, dx, dy, distance_squared) once for every pair of points with |p_i - p_j| < radius_m
  // (radius_m <= cellSize()) where p_i lies in a cell of [cell_begin, cell_end) (cells row by row):
  // the pairs inside the cell, and with the cell to its right and the three above it, so that over
  // all cells every pair comes once, in a fixed order, after half the distance tests of a query per
  // point. (dx, dy) = p_j - p_i.
  template <class Visit>
  void forEachPairWithin(double radius_m, int cell_begin, int cell_end, Visit&& visit) const {
    const double r2 = radius_m * radius_m;
    for (int c = cell_begin; c < cell_end; ++c) {
      const int gx = c % nx_, gy = c / nx_;
      const int end = start_[static_cast<std::size_t>(c) + 1];
      // The slots of the cells after c that can hold a partner: the next cell in the row, and the
      // up to three cells above (consecutive in slot order).
      const int right_end = gx + 1 < nx_ ? start_[static_cast<std::size_t>(c) + 2] : end;
      const int above_begin = gy + 1 < ny_ ? start_[static_cast<std::size_t>(c + nx_ - (gx > 0 ? 1 : 0))] : 0;
      const int above_end = gy + 1 < ny_ ? start_[static_cast<std::size_t>(c + nx_ + (gx + 1 < nx_ ? 2 : 1))] : 0;
      for (int s = start_[static_cast<std::size_t>(c)]; s < end; ++s) {
        const double x = xy_[2 * static_cast<std::size_t>(s)], y = xy_[2 * static_cast<std::size_t>(s) + 1];
        const int i = index_[static_cast<std::size_t>(s)];
        const auto against = [&](int first, int last) {
          for (int t = first; t < last; ++t) {
            const double ex = xy_[2 * static_cast<std::size_t>(t)] - x, ey = xy_[2 * static_cast<std::size_t>(t) + 1] - y;
            const double d2 = ex * ex + ey * ey;
            if (d2 < r2) visit(i, index_[static_cast<std::size_t>(t)], ex, ey, d2);
          }
        };
        against(s + 1, right_end);  // the rest of c, then the cell to the right
        against(above_begin, above_end);
      }
    }
  }

 private:
  int cellOf(double x, double y) const {
    const int cx = std::clamp(static_cast<int>(std::floor(x / cell_m_)), 0, nx_ - 1);
    const int cy = std::clamp(static_cast<int>(std::floor(y / cell_m_)), 0, ny_ - 1);
    return cy * nx_ + cx;
  }

  double cell_m_ = 1.0;
  int nx_ = 1, ny_ = 1;
  std::vector<int> start_;    // cells + 1
  std::vector<int> cursor_;   // cells, during build
  std::vector<int> cell_of_;  // per point
  std::vector<int> index_;    // per slot
  std::vector<double> xy_;    // per slot
};

}  // namespace swarm

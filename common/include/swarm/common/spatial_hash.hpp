// Points hashed into square cells, for neighbour queries in O(1) per point on average: anything
// within one cell side of p lies in p's cell or one of its 8 neighbours. Buckets are chained
// through next_, so inserting allocates nothing, and the order in which a query visits points is
// fixed by the insertion order (results are deterministic). Cells are unbounded (any coordinate).
#pragma once

#include <swarm/common/types.hpp>

#include <cmath>
#include <cstddef>
#include <algorithm>
#include <cstdint>
#include <vector>

namespace swarm {

class SpatialHash {
 public:
  // cell_m: the largest query distance; capacity: the most points (indices 0 .. capacity - 1).
  SpatialHash(double cell_m, int capacity) : cell_m_(cell_m), next_(static_cast<std::size_t>(capacity), -1) {
    std::size_t buckets = 1;
    while (buckets < 2 * static_cast<std::size_t>(capacity) + 16) buckets *= 2;
    head_.assign(buckets, -1);
  }

  double cellSize() const { return cell_m_; }

  // Forgets every point (keeps the memory).
  void clear() { std::fill(head_.begin(), head_.end(), -1); }

  void insert(int index, const Vec2& p) { insert(index, p.x(), p.y()); }
  void insert(int index, double x_m, double y_m) {
    int& head = head_[bucket(cellOf(x_m), cellOf(y_m))];
    next_[static_cast<std::size_t>(index)] = head;
    head = index;
  }

  // Clears and inserts every row of positions (N x 2, N <= capacity) as index = row.
  void rebuild(const PointArray& positions_m) {
    clear();
    for (Eigen::Index i = 0; i < positions_m.rows(); ++i) insert(static_cast<int>(i), positions_m(i, 0), positions_m(i, 1));
  }

  // Calls visit(j) for every inserted index in the 3 x 3 cells around p (maybe more, never fewer),
  // stopping early and returning true as soon as visit returns true.
  template <class Visit>
  bool anyNear(const Vec2& p, Visit&& visit) const {
    return anyNear(p.x(), p.y(), visit);
  }
  template <class Visit>
  bool anyNear(double x_m, double y_m, Visit&& visit) const {
    const long cx = cellOf(x_m);
    const long cy = cellOf(y_m);
    for (long dy = -1; dy <= 1; ++dy)
      for (long dx = -1; dx <= 1; ++dx)
        for (int j = head_[bucket(cx + dx, cy + dy)]; j >= 0; j = next_[static_cast<std::size_t>(j)])
          if (visit(j)) return true;
    return false;
  }

  // Calls visit(j, dx, dy, distance_squared) for every inserted j != self with
  // |p_j - (x, y)| < radius_m (radius_m <= cell size), each once, in a fixed order; positions_m
  // holds the inserted points by index.
  template <class Visit>
  void forEachWithin(const PointArray& positions_m, double x_m, double y_m, double radius_m, int self,
                     Visit&& visit) const {
    const long cx = cellOf(x_m);
    const long cy = cellOf(y_m);
    const double r2 = radius_m * radius_m;
    std::size_t seen[9];
    int buckets = 0;
    for (long dy = -1; dy <= 1; ++dy)
      for (long dx = -1; dx <= 1; ++dx) {
        const std::size_t b = bucket(cx + dx, cy + dy);
        bool repeated = false;
        for (int k = 0; k < buckets; ++k) repeated = repeated || seen[k] == b;
        if (repeated) continue;  // two of the 9 cells share this bucket: walk it once
        seen[buckets++] = b;
        for (int j = head_[b]; j >= 0; j = next_[static_cast<std::size_t>(j)]) {
          if (j == self) continue;
          const double ex = positions_m(j, 0) - x_m, ey = positions_m(j, 1) - y_m;
          const double d2 = ex * ex + ey * ey;
          if (d2 < r2) visit(j, ex, ey, d2);
        }
      }
  }

 private:
  // Clamped to +-2^60 cells (points that far out share the outermost cells: more visits, never fewer),
  // so that a coordinate far beyond the cell size (or NaN) never overflows the index or its neighbours.
  long cellOf(double coordinate_m) const {
    constexpr double kLimit = 1152921504606846976.0;  // 2^60
    const double cell = std::floor(coordinate_m / cell_m_);
    return static_cast<long>(cell >= -kLimit ? std::min(cell, kLimit) : -kLimit);
  }
  std::size_t bucket(long cx, long cy) const {
    const auto h = static_cast<std::uint64_t>(cx) * 0x9E3779B97F4A7C15ull ^
                   static_cast<std::uint64_t>(cy) * 0xC2B2AE3D27D4EB4Full;
    return static_cast<std::size_t>((h ^ (h >> 29)) & (head_.size() - 1));
  }

  double cell_m_;
  std::vector<int> head_;
  std::vector<int> next_;
};

}  // namespace swarm

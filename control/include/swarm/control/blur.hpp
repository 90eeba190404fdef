// A separable Gaussian blur on the grid with reflecting walls (the wall half a cell beyond the
// outermost centre), so no mass leaks out: the target's smoothing, and the density filter's view of
// its estimate at the KDE's bandwidth. The kernel is cut at 4 standard deviations and normalised.
#pragma once

#include <swarm/common/types.hpp>
#include <swarm/control/grid.hpp>

#include <vector>

namespace swarm::control {

class ReflectingBlur {
 public:
  // std_m >= 0 (0: apply() does nothing). Allocates its kernels and a line buffer once.
  ReflectingBlur(const Grid& grid, double std_m);
  double std_m() const { return std_m_; }
  // Blurs field (ny x nx) in place: along x, then along y. Allocates nothing. With stop_phase set,
  // a stop request (common/stop.hpp) is honoured between lines (a fine grid with wide smoothing
  // takes seconds). ContractError for a field of the wrong shape.
  void apply(GridField& field, const char* stop_phase = nullptr);

 private:
  Grid grid_;
  double std_m_;
  std::vector<double> kernel_x_, kernel_y_, line_;
};

}  // namespace swarm::control

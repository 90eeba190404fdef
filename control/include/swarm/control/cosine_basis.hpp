// Densities on the arena [0, W] x [0, H] as Neumann cosine series,
//   f(x, y) = sum_m c_m phi_m(x, y),   phi_m(x, y) = cos(k_m pi x / W) cos(l_m pi y / H),
// the eigenfunctions of the Laplacian with reflecting walls. The Gaussian kernel of bandwidth h
// reflected at the walls with *all* its mirror images is exactly
//   K(x, y; X, Y) = sum_{k,l >= 0} e_k e_l / (W H) * exp(-h^2 pi^2 (k^2 / W^2 + l^2 / H^2) / 2)
//                   * cos(k pi X / W) cos(l pi Y / H) * phi_kl(x, y),     e_0 = 1, e_k = 2 (k >= 1),
// (the Fourier series of a periodised Gaussian), so a robot's own kernel is a coefficient vector and
// the KDE of N robots is the mean of theirs. The basis keeps the modes whose Gaussian damping
// exp(-h^2 pi^2 (k^2/W^2 + l^2/H^2) / 2) is at least `tolerance`; the number of modes is about
// ln(1/tolerance) W H / (2 pi h^2) (384 for the paper's h = 0.045 m on 1 m^2 at tolerance 0.01).
// Everything here is allocation-free after construction and safe to call from several threads.
#pragma once

#include <swarm/common/types.hpp>
#include <swarm/control/grid.hpp>

#include <vector>

namespace swarm::control {

// Coefficient vectors of many robots: row i = robot i.
using CoefficientMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

class CosineBasis {
 public:
  // Throws InputError for a non-positive size, bandwidth or a tolerance outside (0, 1), and when the
  // basis would need more than max_modes modes (a bandwidth too small for the arena).
  CosineBasis(double width_m, double height_m, double bandwidth_m, double tolerance, int max_modes = 4096);

  int size() const { return static_cast<int>(k_.size()); }
  int modesX() const { return modes_x_; }  // largest k + 1
  int modesY() const { return modes_y_; }
  double width() const { return width_m_; }
  double height() const { return height_m_; }
  int k(int m) const { return k_[static_cast<std::size_t>(m)]; }
  int l(int m) const { return l_[static_cast<std::size_t>(m)]; }
  // Index of the constant mode (k = l = 0): its coefficient times W H is the series' mass.
  static constexpr int kConstantMode = 0;

  // The coefficients (size()) of the reflected kernel of a robot at (x_m, y_m).
  void kernelCoefficients(double x_m, double y_m, double* out) const;
  // Adds scale times that kernel's coefficients to out.
  void addKernelCoefficients(double x_m, double y_m, double scale, double* out) const;
  // Adds the kernel at (x_m, y_m) and subtracts the one at (from_x_m, from_y_m), in one pass (the
  // tracking term of dynamic average consensus for a robot that moved).
  void addKernelChange(double from_x_m, double from_y_m, double x_m, double y_m, double* out) const;

  // Modes of row l (all with that l, k = 0, 1, ...) are m = rowStart(l) .. rowStart(l + 1) - 1.
  int rowStart(int l) const { return row_start_[static_cast<std::size_t>(l)]; }
  // The series' value (1/m^2) and gradient (1/m^3) at (x_m, y_m).
  void evaluate(const double* coefficients, double x_m, double y_m, double& value, double& d_dx,
                double& d_dy) const;
  // The series at every cell centre of the grid (ny x nx, resized on the first call).
  void evaluateOnGrid(const double* coefficients, const Grid& grid, GridField& out) const;

  // The series' integral over the arena.
  double mass(const double* coefficients) const { return coefficients[kConstantMode] * width_m_ * height_m_; }
  // ||f_a - f_b||^2 over the arena, by Parseval (phi_m are orthogonal, ||phi_m||^2 = W H / (e_k e_l)).
  double l2DistanceSquared(const double* a, const double* b) const;
  // The same with each series divided by its own mass (both must be positive).
  double normalisedL2DistanceSquared(const double* a, const double* b) const;

 private:
  // cos(k pi x / W), k < count (and the sines) by the Chebyshev recurrence.
  static void cosines(double angle, int count, double* cos_out, double* sin_out);
  static void cosines(double angle, int count, double* cos_out);  // without the sines

  double width_m_, height_m_;
  int modes_x_ = 0, modes_y_ = 0;
  std::vector<int> k_, l_;
  // Modes are stored by l, then k: those of l are m = row_start_[l] + k, k < row_start_[l + 1] -
  // row_start_[l] (the ellipse's k for that l start at 0), so the loops over them run contiguous.
  std::vector<int> row_start_;  // modes_y_ + 1
  std::vector<double> kernel_weight_;  // e_k e_l / (W H) * damping
  std::vector<double> norm_;           // ||phi_m||^2
};

// A series' integral over each of bins_x x bins_y equal rectangles of the arena (the bins of
// control/bins.hpp, index by * bins_x + bx), exactly: the integral of cos(k pi x / W) over a column
// is W / (k pi) (sin(k pi x1 / W) - sin(k pi x0 / W)), so a mass is a separable sum over the modes.
// A robot's own estimate as bin masses (psg-imc with a distributed estimator). Obstacles are not
// cut out: a bin's rectangle is integrated whole.
class CosineRectangleMasses {
 public:
  // Throws InputError for bins < 1.
  CosineRectangleMasses(const CosineBasis& basis, int bins_x, int bins_y);
  int binCount() const { return bins_x_ * bins_y_; }
  // out[binCount()]: the masses of the series with these coefficients (basis.size() of them).
  // Allocates nothing; safe from several threads.
  void masses(const double* coefficients, double* out) const;

 private:
  const CosineBasis& basis_;
  int bins_x_, bins_y_;
  std::vector<double> column_integrals_;  // bins_x x modesX
  std::vector<double> row_integrals_;     // bins_y x modesY
};

}  // namespace swarm::control

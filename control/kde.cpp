// Reflected Gaussian KDE. The three images of a sample along one axis (X, -X, 2L - X) are the
// method of images for a reflecting wall; across two axes the nine 2-D images factor into
// (x images) x (y images), so the 2-D reflected kernel is the outer product of two 1-D
// reflected kernels. The fast path exploits that and truncates each 1-D kernel.
#include <swarm/control/kde.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

namespace swarm::control {

namespace {

// Each 1-D kernel is cut at this many bandwidths. The largest dropped weight is
// exp(-6^2 / 2) = 1.5e-8 of the peak per image (at most two images reach a cell), far below
// kKdeRelativeErrorBound; 5.5 bandwidths (2.7e-7 per image) would leave too little margin.
constexpr double kTruncationBandwidths = 6.0;

// A cell that underflows to 0 (every robot far away) is lifted to this fraction of the
// uniform density, so that p_hat stays strictly positive and the feedback law finite.
constexpr double kFloorFractionOfUniform = 1e-12;

void requireBandwidth(double bandwidth_m) {
  if (!std::isfinite(bandwidth_m) || bandwidth_m <= 0.0)
    throw InputError("KDE bandwidth h = " + std::to_string(bandwidth_m) +
                     " m: must be finite and > 0");
}

// Robots a hair outside the walls (contact slop) are counted at the wall: the images are only
// mass-preserving for samples inside [0, L].
double clampToArena(double v, double extent_m, Eigen::Index robot) {
  if (!std::isfinite(v))
    throw InputError("KDE: robot " + std::to_string(robot) + " has a non-finite position");
  return std::clamp(v, 0.0, extent_m);
}

// Adds exp(-u^2/2), u = (c_k - centre)/h, for cells k in [lo, hi] into w[k - first]. The
// Gaussian on a uniform grid obeys g_{k+1} = g_k r_k, r_{k+1} = r_k q with q = exp(-d^2),
// d = dx/h, so three exps serve the whole window instead of one per cell.
void addGaussianRun(double centre_m, double dx_m, double h_m, int lo, int hi, int first,
                    double* w) {
  if (lo > hi) return;
  const double d = dx_m / h_m;
  const double u0 = ((lo + 0.5) * dx_m - centre_m) / h_m;
  double g = std::exp(-0.5 * u0 * u0);
  double r = std::exp(-u0 * d - 0.5 * d * d);
  const double q = std::exp(-d * d);
  for (int k = lo; k <= hi; ++k) {
    w[k - first] += g;
    g *= r;
    r *= q;
  }
}

// The reflected 1-D kernel (unnormalised) of one sample at x_m on an axis of n cells over
// [0, extent_m], truncated at `reach_m`. Writes the weights of cells [first, first + len).
int fillReflectedWeights(double x_m, double dx_m, int n, double extent_m, double h_m,
                         double reach_m, double* w, int& first) {
  const auto cellsWithin = [&](double centre_m, int& lo, int& hi) {
    lo = std::max(0, static_cast<int>(std::ceil((centre_m - reach_m) / dx_m - 0.5)));
    hi = std::min(n - 1, static_cast<int>(std::floor((centre_m + reach_m) / dx_m - 0.5)));
  };
  int lo = 0, hi = -1;
  cellsWithin(x_m, lo, hi);
  // The sample is inside the arena, so its own window is never empty and covers the windows
  // of both mirror images (they reach only cells between the wall and the sample's reach).
  first = lo;
  const int len = hi - lo + 1;
  std::fill(w, w + len, 0.0);
  addGaussianRun(x_m, dx_m, h_m, lo, hi, first, w);
  for (const double image_m : {-x_m, 2.0 * extent_m - x_m}) {
    int ilo = 0, ihi = -1;
    cellsWithin(image_m, ilo, ihi);
    addGaussianRun(image_m, dx_m, h_m, std::max(ilo, lo), std::min(ihi, hi), first, w);
  }
  return len;
}

void applyPositiveFloor(const Grid& grid, GridField& density) {
  const double floor = kFloorFractionOfUniform / (grid.width_m * grid.height_m);
  density = density.cwiseMax(floor);
}

}  // namespace

void estimateDensityExact(const Grid& grid, double bandwidth_m, const PointArray& positions_m,
                          GridField& density_out) {
  validateGrid(grid);
  requireBandwidth(bandwidth_m);
  density_out.setZero(grid.ny, grid.nx);
  const Eigen::Index n = positions_m.rows();
  if (n == 0) {
    density_out.setConstant(1.0 / (grid.width_m * grid.height_m));
    return;
  }
  const double inv_h = 1.0 / bandwidth_m;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double x = clampToArena(positions_m(i, 0), grid.width_m, i);
    const double y = clampToArena(positions_m(i, 1), grid.height_m, i);
    const double images_x[3] = {x, -x, 2.0 * grid.width_m - x};
    const double images_y[3] = {y, -y, 2.0 * grid.height_m - y};
    for (int iy = 0; iy < grid.ny; ++iy) {
      const double cy = grid.cellCenterY(iy);
      for (int ix = 0; ix < grid.nx; ++ix) {
        const double cx = grid.cellCenterX(ix);
        double sum = 0.0;
        for (const double sx : images_x)
          for (const double sy : images_y) {
            const double ux = (cx - sx) * inv_h, uy = (cy - sy) * inv_h;
            sum += std::exp(-0.5 * (ux * ux + uy * uy));
          }
        density_out(iy, ix) += sum;
      }
    }
  }
  // K(u) = exp(-|u|^2 / 2) / (2 pi); p_hat = sum K / (N h^2).
  density_out *= 1.0 / (2.0 * std::numbers::pi * static_cast<double>(n) * bandwidth_m *
                        bandwidth_m);
  applyPositiveFloor(grid, density_out);
}

KernelDensityEstimator::KernelDensityEstimator(const Grid& grid, double bandwidth_m,
                                               int max_robots)
    : grid_(grid), bandwidth_m_(bandwidth_m) {
  validateGrid(grid);
  requireBandwidth(bandwidth_m);
  if (max_robots < 0)
    throw InputError("KDE max_robots = " + std::to_string(max_robots) + ": must be >= 0");
  max_robots_ = max_robots;
  // One robot's 1-D weights at a time: the scratch is per axis, independent of N.
  scratch_x_.assign(static_cast<std::size_t>(grid.nx), 0.0);
  scratch_y_.assign(static_cast<std::size_t>(grid.ny), 0.0);
}

void KernelDensityEstimator::estimate(const PointArray& positions_m, GridField& density_out,
                                      const std::vector<unsigned char>* active) {
  const Eigen::Index n = positions_m.rows();
  if (n > max_robots_)
    throw InputError("KDE: " + std::to_string(n) + " robots, but the estimator was built for " +
                     std::to_string(max_robots_));
  if (active != nullptr && static_cast<Eigen::Index>(active->size()) != n)
    throw InputError("KDE: active mask has " + std::to_string(active->size()) +
                     " entries for " + std::to_string(n) + " robots");
  if (density_out.rows() != grid_.ny || density_out.cols() != grid_.nx)
    density_out.resize(grid_.ny, grid_.nx);  // first call only
  density_out.setZero();

  const double reach_m = kTruncationBandwidths * bandwidth_m_;
  const double dx = grid_.dx(), dy = grid_.dy();
  double* const wx = scratch_x_.data();
  double* const wy = scratch_y_.data();
  Eigen::Index counted = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (active != nullptr && (*active)[static_cast<std::size_t>(i)] == 0) continue;
    ++counted;
    const double x = clampToArena(positions_m(i, 0), grid_.width_m, i);
    const double y = clampToArena(positions_m(i, 1), grid_.height_m, i);
    int x0 = 0, y0 = 0;
    const int nwx = fillReflectedWeights(x, dx, grid_.nx, grid_.width_m, bandwidth_m_, reach_m,
                                         wx, x0);
    const int nwy = fillReflectedWeights(y, dy, grid_.ny, grid_.height_m, bandwidth_m_,
                                         reach_m, wy, y0);
    // The outer product wy wx^T into the window; scratch and output never alias.
    const double* __restrict__ wxr = wx;
    for (int ky = 0; ky < nwy; ++ky) {
      double* __restrict__ row =
          density_out.data() + static_cast<Eigen::Index>(y0 + ky) * grid_.nx + x0;
      const double wyk = wy[ky];
      for (int kx = 0; kx < nwx; ++kx) row[kx] += wyk * wxr[kx];
    }
  }
  if (counted == 0) {
    density_out.setConstant(1.0 / (grid_.width_m * grid_.height_m));
    return;
  }
  density_out *= 1.0 / (2.0 * std::numbers::pi * static_cast<double>(counted) * bandwidth_m_ *
                        bandwidth_m_);
  applyPositiveFloor(grid_, density_out);
}

}  // namespace swarm::control

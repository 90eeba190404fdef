#include <swarm/control/cosine_basis.hpp>

#include <swarm/common/format.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

namespace swarm::control {
namespace {

// Per axis: the evaluation tables live on the stack.
constexpr int kMaxModesPerAxis = 512;

}  // namespace

CosineBasis::CosineBasis(double width_m, double height_m, double bandwidth_m, double tolerance, int max_modes)
    : width_m_(width_m), height_m_(height_m) {
  if (!(width_m > 0.0) || !(height_m > 0.0) || !std::isfinite(width_m) || !std::isfinite(height_m))
    throw InputError("cosine basis: arena " + formatNumber(width_m) + " m x " + formatNumber(height_m) +
                     " m: must be finite and > 0");
  if (!(bandwidth_m > 0.0) || !std::isfinite(bandwidth_m))
    throw InputError("cosine basis: bandwidth h = " + formatNumber(bandwidth_m) + " m: must be finite and > 0");
  if (!(tolerance > 0.0 && tolerance < 1.0))
    throw InputError("cosine basis: mode tolerance = " + formatNumber(tolerance) + ": must be in (0, 1)");
  // Keep (k, l) with h^2 pi^2 (k^2/W^2 + l^2/H^2) / 2 <= ln(1/tolerance): an ellipse of modes.
  const double budget = 2.0 * std::log(1.0 / tolerance) / (bandwidth_m * bandwidth_m * std::numbers::pi * std::numbers::pi);
  // In double until bounded: a bandwidth far below the arena's size would overflow int.
  const double modes_x = std::floor(width_m * std::sqrt(budget)) + 1.0;
  const double modes_y = std::floor(height_m * std::sqrt(budget)) + 1.0;
  const double approximate = std::numbers::pi / 4.0 * modes_x * modes_y;
  if (!(modes_x <= kMaxModesPerAxis && modes_y <= kMaxModesPerAxis && approximate <= 2.0 * max_modes))
    throw InputError("cosine basis: bandwidth " + formatNumber(bandwidth_m) + " m on a " + formatNumber(width_m) + " x " +
                     formatNumber(height_m) + " m arena needs about " + formatNumber(std::round(approximate)) +
                     " modes, more than the " + std::to_string(max_modes) +
                     " allowed: raise the bandwidth or the mode tolerance");
  const int kx = static_cast<int>(modes_x), ky = static_cast<int>(modes_y);
  for (int l = 0; l < ky; ++l)
    for (int k = 0; k < kx; ++k) {
      const double q = (k * k) / (width_m * width_m) + (l * l) / (height_m * height_m);
      if (q > budget) continue;
      const double damping = std::exp(-0.5 * bandwidth_m * bandwidth_m * std::numbers::pi * std::numbers::pi * q);
      const double ek = k == 0 ? 1.0 : 2.0, el = l == 0 ? 1.0 : 2.0;
      k_.push_back(k);
      l_.push_back(l);
      kernel_weight_.push_back(ek * el / (width_m * height_m) * damping);
      norm_.push_back(width_m * height_m / (ek * el));
      modes_x_ = std::max(modes_x_, k + 1);
      modes_y_ = std::max(modes_y_, l + 1);
    }
  row_start_.assign(static_cast<std::size_t>(modes_y_) + 1, 0);
  for (int m = 0; m < size(); ++m) ++row_start_[static_cast<std::size_t>(l_[static_cast<std::size_t>(m)]) + 1];
  for (int l = 0; l < modes_y_; ++l) row_start_[static_cast<std::size_t>(l) + 1] += row_start_[static_cast<std::size_t>(l)];
  if (size() > max_modes)
    throw InputError("cosine basis: bandwidth " + formatNumber(bandwidth_m) + " m needs " + std::to_string(size()) +
                     " modes, more than the " + std::to_string(max_modes) + " allowed: raise the bandwidth or the mode tolerance");
}

void CosineBasis::cosines(double angle, int count, double* c, double* s) {
  // cos((k + 1) a) = 2 cos a cos(k a) - cos((k - 1) a), and the same for sines; the error grows
  // like k ulps, far below the truncation for the few hundred modes used.
  const double ca = std::cos(angle), sa = std::sin(angle);
  c[0] = 1.0;
  s[0] = 0.0;
  if (count > 1) {
    c[1] = ca;
    s[1] = sa;
  }
  for (int k = 2; k < count; ++k) {
    c[k] = 2.0 * ca * c[k - 1] - c[k - 2];
    s[k] = 2.0 * ca * s[k - 1] - s[k - 2];
  }
}

void CosineBasis::cosines(double angle, int count, double* c) {
  const double ca = std::cos(angle);
  c[0] = 1.0;
  if (count > 1) c[1] = ca;
  for (int k = 2; k < count; ++k) c[k] = 2.0 * ca * c[k - 1] - c[k - 2];
}

void CosineBasis::kernelCoefficients(double x_m, double y_m, double* out) const {
  std::fill(out, out + size(), 0.0);
  addKernelCoefficients(x_m, y_m, 1.0, out);
}

void CosineBasis::addKernelCoefficients(double x_m, double y_m, double scale, double* out) const {
  double cx[kMaxModesPerAxis], cy[kMaxModesPerAxis];
  cosines(std::numbers::pi * x_m / width_m_, modes_x_, cx);
  cosines(std::numbers::pi * y_m / height_m_, modes_y_, cy);
  const double* w = kernel_weight_.data();
  for (int l = 0; l < modes_y_; ++l) {
    const double c = cy[l];
    for (int m = row_start_[l], k = 0; m < row_start_[l + 1]; ++m, ++k) out[m] += scale * w[m] * cx[k] * c;
  }
}

void CosineBasis::addKernelChange(double from_x_m, double from_y_m, double x_m, double y_m, double* out) const {
  double cx[kMaxModesPerAxis], cy[kMaxModesPerAxis], fx[kMaxModesPerAxis], fy[kMaxModesPerAxis];
  cosines(std::numbers::pi * x_m / width_m_, modes_x_, cx);
  cosines(std::numbers::pi * y_m / height_m_, modes_y_, cy);
  cosines(std::numbers::pi * from_x_m / width_m_, modes_x_, fx);
  cosines(std::numbers::pi * from_y_m / height_m_, modes_y_, fy);
  const double* w = kernel_weight_.data();
  for (int l = 0; l < modes_y_; ++l) {
    const double c = cy[l], f = fy[l];
    for (int m = row_start_[l], k = 0; m < row_start_[l + 1]; ++m, ++k) out[m] += w[m] * (cx[k] * c - fx[k] * f);
  }
}

// Per l, the sums over k first (contiguous, four lanes), then weighted by l's cosine and sine:
// f = sum_l cos(l y) S_l with S_l = sum_k c_kl cos(k x), and the gradients alike.
void CosineBasis::evaluate(const double* coefficients, double x_m, double y_m, double& value, double& d_dx,
                           double& d_dy) const {
  double cx[kMaxModesPerAxis], sx[kMaxModesPerAxis], cy[kMaxModesPerAxis], sy[kMaxModesPerAxis];
  cosines(std::numbers::pi * x_m / width_m_, modes_x_, cx, sx);
  cosines(std::numbers::pi * y_m / height_m_, modes_y_, cy, sy);
  const double fx = std::numbers::pi / width_m_, fy = std::numbers::pi / height_m_;
  double dcx[kMaxModesPerAxis];  // d/dx cos(k pi x / W)
  for (int k = 0; k < modes_x_; ++k) dcx[k] = -(fx * k) * sx[k];
  double v = 0.0, gx = 0.0, gy = 0.0;
  for (int l = 0; l < modes_y_; ++l) {
    const double* c = coefficients + row_start_[l];
    const int count = row_start_[l + 1] - row_start_[l];
    double s[4] = {0.0, 0.0, 0.0, 0.0}, t[4] = {0.0, 0.0, 0.0, 0.0};
    int k = 0;
    for (; k + 4 <= count; k += 4)
      for (int j = 0; j < 4; ++j) {
        s[j] += c[k + j] * cx[k + j];
        t[j] += c[k + j] * dcx[k + j];
      }
    for (int j = 0; k < count; ++k, ++j) {
      s[j] += c[k] * cx[k];
      t[j] += c[k] * dcx[k];
    }
    const double row = (s[0] + s[1]) + (s[2] + s[3]), row_dx = (t[0] + t[1]) + (t[2] + t[3]);
    v += cy[l] * row;
    gx += cy[l] * row_dx;
    gy -= (fy * l) * sy[l] * row;
  }
  value = v;
  d_dx = gx;
  d_dy = gy;
}

void CosineBasis::evaluateOnGrid(const double* coefficients, const Grid& grid, GridField& out) const {
  if (out.rows() != grid.ny || out.cols() != grid.nx) out.resize(grid.ny, grid.nx);
  double cy[kMaxModesPerAxis], sy[kMaxModesPerAxis];
  double cx[kMaxModesPerAxis], sx[kMaxModesPerAxis];
  const int n = size();
  for (int iy = 0; iy < grid.ny; ++iy) {
    cosines(std::numbers::pi * grid.cellCenterY(iy) / height_m_, modes_y_, cy, sy);
    for (int ix = 0; ix < grid.nx; ++ix) {
      cosines(std::numbers::pi * grid.cellCenterX(ix) / width_m_, modes_x_, cx, sx);
      double v = 0.0;
      for (int m = 0; m < n; ++m) v += coefficients[m] * cx[k_[m]] * cy[l_[m]];
      out(iy, ix) = v;
    }
  }
}

double CosineBasis::l2DistanceSquared(const double* a, const double* b) const {
  double sum = 0.0;
  const int n = size();
  for (int m = 0; m < n; ++m) {
    const double d = a[m] - b[m];
    sum += norm_[m] * d * d;
  }
  return sum;
}

double CosineBasis::normalisedL2DistanceSquared(const double* a, const double* b) const {
  const double ma = 1.0 / mass(a), mb = 1.0 / mass(b);
  double sum = 0.0;
  const int n = size();
  for (int m = 0; m < n; ++m) {
    const double d = a[m] * ma - b[m] * mb;
    sum += norm_[m] * d * d;
  }
  return sum;
}

namespace {
// Integrals of cos(k pi u / L) over each of `parts` equal pieces of [0, L], k < modes.
std::vector<double> pieceIntegrals(double length_m, int parts, int modes) {
  std::vector<double> out(static_cast<std::size_t>(parts) * modes);
  for (int p = 0; p < parts; ++p) {
    const double u0 = length_m * p / parts, u1 = length_m * (p + 1) / parts;
    for (int k = 0; k < modes; ++k) {
      const double f = std::numbers::pi * k / length_m;
      out[static_cast<std::size_t>(p) * modes + k] = k == 0 ? u1 - u0 : (std::sin(f * u1) - std::sin(f * u0)) / f;
    }
  }
  return out;
}
}  // namespace

CosineRectangleMasses::CosineRectangleMasses(const CosineBasis& basis, int bins_x, int bins_y)
    : basis_(basis), bins_x_(bins_x), bins_y_(bins_y) {
  if (bins_x < 1 || bins_y < 1)
    throw InputError("cosine bin masses: " + std::to_string(bins_x) + " x " + std::to_string(bins_y) +
                     " bins (need at least 1 x 1)");
  column_integrals_ = pieceIntegrals(basis.width(), bins_x, basis.modesX());
  row_integrals_ = pieceIntegrals(basis.height(), bins_y, basis.modesY());
}

void CosineRectangleMasses::masses(const double* coefficients, double* out) const {
  const int mx = basis_.modesX(), my = basis_.modesY();
  double by_k[kMaxModesPerAxis];
  for (int by = 0; by < bins_y_; ++by) {
    const double* iy = row_integrals_.data() + static_cast<std::size_t>(by) * my;
    std::fill(by_k, by_k + mx, 0.0);
    for (int l = 0; l < my; ++l) {
      const double w = iy[l];
      for (int m = basis_.rowStart(l), k = 0; m < basis_.rowStart(l + 1); ++m, ++k) by_k[k] += coefficients[m] * w;
    }
    for (int bx = 0; bx < bins_x_; ++bx) {
      const double* ix = column_integrals_.data() + static_cast<std::size_t>(bx) * mx;
      double mass = 0.0;
      for (int k = 0; k < mx; ++k) mass += by_k[k] * ix[k];
      out[by * bins_x_ + bx] = mass;
    }
  }
}

}  // namespace swarm::control

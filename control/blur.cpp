#include <swarm/control/blur.hpp>

#include <swarm/common/stop.hpp>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

namespace swarm::control {
namespace {

constexpr double kTruncationStd = 4.0;

// Index reflected into [0, n) (the wall lies half a cell beyond the outermost centre).
int reflectIndex(int k, int n) {
  const int period = 2 * n;
  k %= period;
  if (k < 0) k += period;
  return k < n ? k : period - 1 - k;
}

std::vector<double> gaussianKernel(double std_m, double d_m) {
  if (!(std_m > 0.0)) return {};
  const int radius = static_cast<int>(std::ceil(kTruncationStd * std_m / d_m));
  if (radius == 0) return {};
  std::vector<double> kernel(static_cast<std::size_t>(2 * radius + 1));
  for (int k = -radius; k <= radius; ++k)
    kernel[static_cast<std::size_t>(k + radius)] = std::exp(-0.5 * std::pow(k * d_m / std_m, 2));
  const double total = std::accumulate(kernel.begin(), kernel.end(), 0.0);
  for (double& w : kernel) w /= total;
  return kernel;
}

void blurLines(const std::vector<double>& kernel, int n, Eigen::Index count, Eigen::Index line_stride,
               Eigen::Index step, double* data, std::vector<double>& line, const char* stop_phase) {
  if (kernel.empty()) return;
  const int radius = static_cast<int>(kernel.size() / 2);
  for (Eigen::Index l = 0; l < count; ++l) {
    if (stop_phase) throwIfStopRequested(stop_phase);
    double* base = data + l * line_stride;
    for (int i = 0; i < n; ++i) line[static_cast<std::size_t>(i)] = base[i * step];
    for (int i = 0; i < n; ++i) {
      double sum = 0.0;
      for (int k = -radius; k <= radius; ++k)
        sum += kernel[static_cast<std::size_t>(k + radius)] * line[static_cast<std::size_t>(reflectIndex(i + k, n))];
      base[i * step] = sum;
    }
  }
}

}  // namespace

ReflectingBlur::ReflectingBlur(const Grid& grid, double std_m)
    : grid_(grid),
      std_m_(std_m),
      kernel_x_(gaussianKernel(std_m, grid.dx())),
      kernel_y_(gaussianKernel(std_m, grid.dy())),
      line_(static_cast<std::size_t>(std::max(grid.nx, grid.ny))) {}

void ReflectingBlur::apply(GridField& field, const char* stop_phase) {
  if (field.rows() != grid_.ny || field.cols() != grid_.nx)
    throw ContractError("ReflectingBlur: field is " + std::to_string(field.rows()) + " x " +
                        std::to_string(field.cols()) + ", grid is " + std::to_string(grid_.ny) + " x " +
                        std::to_string(grid_.nx));
  blurLines(kernel_x_, grid_.nx, grid_.ny, grid_.nx, 1, field.data(), line_, stop_phase);  // along x, row by row
  blurLines(kernel_y_, grid_.ny, grid_.nx, 1, grid_.nx, field.data(), line_, stop_phase);  // along y, column by column
}

}  // namespace swarm::control

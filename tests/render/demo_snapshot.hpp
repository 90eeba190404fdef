// A plausible Fig. 2-like snapshot without the simulation (render/ must not depend on control/):
// robots drift from uniform towards a two-blob target as t grows; p_hat is a Gaussian KDE; v follows
// v = alpha (grad p* - grad p_hat) / p_hat.
#pragma once

#include <cmath>
#include <random>

#include "swarm/render/snapshot.hpp"

namespace swarm::render::testing {

inline GridField demoTarget(int g) {
  GridField p(g, g);
  for (int r = 0; r < g; ++r)
    for (int c = 0; c < g; ++c) {
      const double x = (c + 0.5) / g, y = (r + 0.5) / g;
      const auto blob = [&](double cx, double cy, double s) {
        return std::exp(-((x - cx) * (x - cx) + (y - cy) * (y - cy)) / (2 * s * s));
      };
      p(r, c) = blob(0.3, 0.7, 0.09) + 0.7 * blob(0.7, 0.3, 0.11) + 1e-3;
    }
  return p / (p.sum() / (g * g));  // integrates to 1 over the unit square
}

inline Snapshot makeDemoSnapshot(int n, double t, bool obstacles = false, int g = 64, unsigned seed = 7) {
  Snapshot s;
  s.time_s = t;
  s.p_star = demoTarget(g);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uni(0, 1);
  std::normal_distribution<double> gauss(0, 1);
  const double f = 1 - std::exp(-t / 3);
  s.positions_m.resize(n, 2);
  s.radii_m = ScalarArray::Constant(n, 0.006);
  for (int i = 0; i < n; ++i) {
    double x = uni(rng), y = uni(rng);
    if (uni(rng) < f) {
      const bool first = uni(rng) < 0.55;
      x = (first ? 0.3 : 0.7) + gauss(rng) * (first ? 0.09 : 0.11);
      y = (first ? 0.7 : 0.3) + gauss(rng) * (first ? 0.09 : 0.11);
    }
    s.positions_m(i, 0) = std::clamp(x, 0.01, 0.99);
    s.positions_m(i, 1) = std::clamp(y, 0.01, 0.99);
  }
  // Truncated Gaussian KDE, h = 0.045 as in the paper.
  const double h = 0.045, cell = 1.0 / g;
  s.p_hat = GridField::Constant(g, g, 1e-4);
  const int reach = static_cast<int>(std::ceil(3 * h / cell));
  for (int i = 0; i < n; ++i) {
    const int ci = static_cast<int>(s.positions_m(i, 0) / cell), ri = static_cast<int>(s.positions_m(i, 1) / cell);
    for (int r = std::max(0, ri - reach); r <= std::min(g - 1, ri + reach); ++r)
      for (int c = std::max(0, ci - reach); c <= std::min(g - 1, ci + reach); ++c) {
        const double dx = (c + 0.5) * cell - s.positions_m(i, 0), dy = (r + 0.5) * cell - s.positions_m(i, 1);
        s.p_hat(r, c) += std::exp(-(dx * dx + dy * dy) / (2 * h * h)) / (2 * M_PI * h * h * n);
      }
  }
  const GridField diff = s.p_star - s.p_hat;
  s.l2_error = std::sqrt(diff.array().square().sum() * cell * cell);
  const double alpha = 0.03;
  s.vx.resize(g, g);
  s.vy.resize(g, g);
  for (int r = 0; r < g; ++r)
    for (int c = 0; c < g; ++c) {
      const int c0 = std::max(c - 1, 0), c1 = std::min(c + 1, g - 1), r0 = std::max(r - 1, 0), r1 = std::min(r + 1, g - 1);
      s.vx(r, c) = alpha * (diff(r, c1) - diff(r, c0)) / ((c1 - c0) * cell) / s.p_hat(r, c);
      s.vy(r, c) = alpha * (diff(r1, c) - diff(r0, c)) / ((r1 - r0) * cell) / s.p_hat(r, c);
    }
  s.velocity_targets_m_per_s.resize(n, 2);
  for (int i = 0; i < n; ++i) {
    const int c = std::min(g - 1, static_cast<int>(s.positions_m(i, 0) / cell));
    const int r = std::min(g - 1, static_cast<int>(s.positions_m(i, 1) / cell));
    const double vx = s.vx(r, c), vy = s.vy(r, c), sp = std::hypot(vx, vy), limit = 0.5;
    const double k = sp > limit ? limit / sp : 1.0;
    s.velocity_targets_m_per_s(i, 0) = vx * k;
    s.velocity_targets_m_per_s(i, 1) = vy * k;
  }
  if (obstacles) {
    ObstacleOutline circle;
    circle.is_circle = true;
    circle.center_m = {0.75, 0.75};
    circle.radius_m = 0.08;
    ObstacleOutline box;
    box.vertices_m = {{0.15, 0.15}, {0.3, 0.15}, {0.3, 0.25}, {0.15, 0.25}};
    s.obstacles = {circle, box};
  }
  return s;
}

}  // namespace swarm::render::testing

#include <swarm/control/feedback_field.hpp>

#include <swarm/common/parallel.hpp>

#include <algorithm>
#include <cmath>
#include <string>

namespace swarm::control {

namespace {

void requireGridShape(const Grid& grid, const GridField& field, const char* what) {
  if (field.rows() != grid.ny || field.cols() != grid.nx)
    throw ContractError(std::string(what) + " is " + std::to_string(field.rows()) + " x " +
                     std::to_string(field.cols()) + ", grid is " + std::to_string(grid.ny) +
                     " x " + std::to_string(grid.nx));
}

// Same direction, capped magnitude: a departure from the paper (see docs/controller.md). Squared
// comparison (std::hypot's overflow care cost ~20 ns a robot). The candidate shrink is inf or NaN
// only for robots that are not limited, and then unused. A whole block at a time, so it vectorises:
// square root and division share one unit, and one robot at a time the limiter was 60% of the
// sampler where most of the swarm is limited. Returns how many were limited.
template <int kBlock>
int limitBlock(double* bx, double* by, double max_speed_m_per_s, double max_squared) {
  int over_count = 0;
  for (int k = 0; k < kBlock; ++k) {
    const double speed_squared = bx[k] * bx[k] + by[k] * by[k];
    const bool over = speed_squared > max_squared;
    const double shrink = over ? max_speed_m_per_s / std::sqrt(speed_squared) : 1.0;
    bx[k] *= shrink;
    by[k] *= shrink;
    over_count += over ? 1 : 0;
  }
  return over_count;
}

void requireSpeedLimit(double max_speed_m_per_s) {
  if (std::isnan(max_speed_m_per_s) || max_speed_m_per_s <= 0.0)
    throw ContractError("max speed = " + std::to_string(max_speed_m_per_s) + " m/s: must be > 0 (infinity = no limit)");
}

void resizeToGrid(const Grid& grid, GridField& field) {
  if (field.rows() != grid.ny || field.cols() != grid.nx) field.resize(grid.ny, grid.nx);
}

// Derivative along `width` side-by-side lines of n samples at spacing h: sample k of line w at
// f[k * stride + w], written likewise to df. Central inside (second order); at the two ends the
// second-order one-sided stencil (-3 f0 + 4 f1 - f2) / 2h, so the wall cells are as accurate as the
// inside (first-order when only two samples exist). Lines along y are the grid's columns side by
// side (width nx, contiguous: the inner loop vectorises); along x, one row at a time.
void differentiateLines(const double* f, double* df, int n, Eigen::Index stride, Eigen::Index width, double h) {
  const auto at = [&](int k) { return f + k * stride; };
  const auto out = [&](int k) { return df + k * stride; };
  const double inv_2h = 0.5 / h;
  if (n == 2) {
    for (Eigen::Index w = 0; w < width; ++w) out(0)[w] = out(1)[w] = (at(1)[w] - at(0)[w]) / h;
    return;
  }
  for (Eigen::Index w = 0; w < width; ++w) out(0)[w] = (-3.0 * at(0)[w] + 4.0 * at(1)[w] - at(2)[w]) * inv_2h;
  for (int k = 1; k < n - 1; ++k) {
    const double* const next = at(k + 1);
    const double* const previous = at(k - 1);
    double* const d = out(k);
    for (Eigen::Index w = 0; w < width; ++w) d[w] = (next[w] - previous[w]) * inv_2h;
  }
  for (Eigen::Index w = 0; w < width; ++w)
    out(n - 1)[w] = (3.0 * at(n - 1)[w] - 4.0 * at(n - 2)[w] + at(n - 3)[w]) * inv_2h;
}

}  // namespace

void computeGradient(const Grid& grid, const GridField& f, GridField& df_dx, GridField& df_dy) {
  requireGridShape(grid, f, "computeGradient: field");
  resizeToGrid(grid, df_dx);
  resizeToGrid(grid, df_dy);
  const Eigen::Index nx = grid.nx;
  for (int iy = 0; iy < grid.ny; ++iy)
    differentiateLines(f.data() + iy * nx, df_dx.data() + iy * nx, grid.nx, 1, 1, grid.dx());
  differentiateLines(f.data(), df_dy.data(), grid.ny, nx, nx, grid.dy());
}

void computeFeedbackField(const Grid& grid, const GridField& p_hat, const GridField& p_star,
                          const FeedbackParams& params, GridField& vx_out, GridField& vy_out,
                          FieldScratch& scratch) {
  requireGridShape(grid, p_hat, "computeFeedbackField: p_hat");
  requireGridShape(grid, p_star, "computeFeedbackField: p_star");
  // The gradient is linear, so with constant alpha and sigma
  //   alpha grad(p_hat - p_star) - grad(sigma p_hat) = (alpha - sigma) grad p_hat - alpha grad p_star;
  // grad p_star goes into the outputs first, so no third scratch field is needed.
  computeGradient(grid, p_hat, scratch.grad_x, scratch.grad_y);
  computeGradient(grid, p_star, vx_out, vy_out);
  const double a = params.alpha_m2_per_s, s = params.sigma_m2_per_s;
  vx_out = -((a - s) * scratch.grad_x.array() - a * vx_out.array()) / p_hat.array();
  vy_out = -((a - s) * scratch.grad_y.array() - a * vy_out.array()) / p_hat.array();
}

int sampleVelocityTargets(const Grid& grid, const GridField& vx, const GridField& vy,
                          const PointArray& positions_m, double max_speed_m_per_s,
                          PointArray& targets_out) {
  requireGridShape(grid, vx, "sampleVelocityTargets: vx");
  requireGridShape(grid, vy, "sampleVelocityTargets: vy");
  requireSpeedLimit(max_speed_m_per_s);
  const Eigen::Index n = positions_m.rows();
  if (targets_out.rows() != n) targets_out.resize(n, 2);

  // Times the inverse spacing: a division per robot and axis was most of this loop's cost.
  const double inv_dx = grid.nx / grid.width_m, inv_dy = grid.ny / grid.height_m;
  // Robots are independent: fixed chunks (a function of n only) keep the result, and the
  // limited count summed in chunk order, identical for any thread count.
  constexpr int kMaxChunks = 64;
  const int chunks = chunkCount(n, 16384, kMaxChunks);
  int limited_per_chunk[kMaxChunks] = {};
  // Raw restrict pointers: through Eigen's accessors every store to targets_out may alias the
  // fields and positions, so their data pointers were reloaded for every robot.
  const double* __restrict__ pos = positions_m.data();
  const double* __restrict__ fx = vx.data();
  const double* __restrict__ fy = vy.data();
  double* __restrict__ out = targets_out.data();
  const int nx = grid.nx;
  const double max_squared = max_speed_m_per_s * max_speed_m_per_s;
  defaultThreadPool().run(chunks, [&](int chunk) {
    const Eigen::Index begin = n * chunk / chunks, end = n * (chunk + 1) / chunks;
    int limited = 0;
    // Blocks of robots in two passes: interpolate (gathers), then limit the whole block.
    constexpr int kBlock = 64;
    alignas(64) double bx[kBlock], by[kBlock];
    for (Eigen::Index block = begin; block < end; block += kBlock) {
      const int count = static_cast<int>(std::min<Eigen::Index>(kBlock, end - block));
      for (int k = 0; k < count; ++k) {
        const Eigen::Index i = block + k;
        const double x = pos[2 * i], y = pos[2 * i + 1];
        if (!std::isfinite(x) || !std::isfinite(y))
          throw ContractError("sampleVelocityTargets: robot " + std::to_string(i) + " has a non-finite position");
        int ix = 0, iy = 0;
        double tx = 0.0, ty = 0.0;
        locateCell(x, inv_dx, grid.nx, ix, tx);
        locateCell(y, inv_dy, grid.ny, iy, ty);
        const Eigen::Index corner = static_cast<Eigen::Index>(iy) * nx + ix;
        const auto bilinear = [&](const double* f) {
          const double lower = (1.0 - tx) * f[corner] + tx * f[corner + 1];
          const double upper = (1.0 - tx) * f[corner + nx] + tx * f[corner + nx + 1];
          return (1.0 - ty) * lower + ty * upper;
        };
        bx[k] = bilinear(fx);
        by[k] = bilinear(fy);
      }
      for (int k = count; k < kBlock; ++k) bx[k] = by[k] = 0.0;  // a full block always vectorises
      limited += limitBlock<kBlock>(bx, by, max_speed_m_per_s, max_squared);
      for (int k = 0; k < count; ++k) {
        out[2 * (block + k)] = bx[k];
        out[2 * (block + k) + 1] = by[k];
      }
    }
    limited_per_chunk[chunk] = limited;
  });
  int limited = 0;
  for (int c = 0; c < chunks; ++c) limited += limited_per_chunk[c];
  return limited;
}

int limitSpeeds(PointArray& velocities_m_per_s, double max_speed_m_per_s) {
  requireSpeedLimit(max_speed_m_per_s);
  if (std::isinf(max_speed_m_per_s)) return 0;
  const Eigen::Index n = velocities_m_per_s.rows();
  constexpr int kMaxChunks = 64;
  const int chunks = chunkCount(n, 16384, kMaxChunks);
  int limited_per_chunk[kMaxChunks] = {};
  double* __restrict__ v = velocities_m_per_s.data();
  const double max_squared = max_speed_m_per_s * max_speed_m_per_s;
  defaultThreadPool().run(chunks, [&](int chunk) {
    const Eigen::Index begin = n * chunk / chunks, end = n * (chunk + 1) / chunks;
    constexpr int kBlock = 64;
    alignas(64) double bx[kBlock], by[kBlock];
    int limited = 0;
    for (Eigen::Index block = begin; block < end; block += kBlock) {
      const int count = static_cast<int>(std::min<Eigen::Index>(kBlock, end - block));
      for (int k = 0; k < count; ++k) {
        bx[k] = v[2 * (block + k)];
        by[k] = v[2 * (block + k) + 1];
      }
      for (int k = count; k < kBlock; ++k) bx[k] = by[k] = 0.0;
      const int over = limitBlock<kBlock>(bx, by, max_speed_m_per_s, max_squared);
      if (over == 0) continue;  // unchanged (x * 1.0 == x): no store, which is most blocks of a settled swarm
      limited += over;
      for (int k = 0; k < count; ++k) {
        v[2 * (block + k)] = bx[k];
        v[2 * (block + k) + 1] = by[k];
      }
    }
    limited_per_chunk[chunk] = limited;
  });
  int limited = 0;
  for (int c = 0; c < chunks; ++c) limited += limited_per_chunk[c];
  return limited;
}

}  // namespace swarm::control

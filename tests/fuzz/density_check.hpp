// The contract every target density must keep, checked after each fuzz input.
#pragma once

#include <swarm/control/grid.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace swarm::fuzz {

// Aborts (so libFuzzer reports the input) unless p is finite, > 0 everywhere and has mass 1.
inline void checkDensity(const control::Grid& grid, const GridField& p) {
  const auto fail = [](const char* why) {
    std::fprintf(stderr, "density contract broken: %s\n", why);
    std::abort();
  };
  if (p.rows() != grid.ny || p.cols() != grid.nx) fail("wrong shape");
  if (!p.allFinite()) fail("non-finite value");
  if (!(p.minCoeff() > 0.0)) fail("non-positive density");
  if (!(std::abs(control::integrate(grid, p) - 1.0) < 1e-9)) fail("mass != 1");
}

}  // namespace swarm::fuzz

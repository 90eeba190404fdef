// Shortening a 2-vector to a largest length, as the trackers and plants saturate their forces,
// accelerations and impulses. Squared comparison: the square root only for vectors that are over.
#pragma once

#include <cmath>

namespace swarm {

// Scales (x, y) down to length max_length when it is longer; returns whether it was.
inline bool clampLength(double& x, double& y, double max_length) {
  const double squared = x * x + y * y;
  if (!(squared > max_length * max_length)) return false;
  const double shrink = max_length / std::sqrt(squared);
  x *= shrink;
  y *= shrink;
  return true;
}

}  // namespace swarm

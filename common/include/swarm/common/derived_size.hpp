// Sizes a run derives from its parameters: sub-cells, projection bins, cell-list cells, kernel modes.
// Each is computed in double, where an overflow cannot wrap into a small or negative int, and bounded
// before anything is sized from it. A component's constructor and the configuration's validation use
// the same formula and this one check, so a bad configuration is refused up front (naming the
// parameters it comes from) and a direct caller gets the same message instead of a crash or a hang.
#pragma once

#include <swarm/common/format.hpp>
#include <swarm/common/types.hpp>

#include <cmath>
#include <string>

namespace swarm {

// Elements one derived array may hold: int indices and offsets stay exact, and an array of doubles
// stays within 2 GiB.
inline constexpr double kMaxDerivedElements = 268435456.0;  // 2^28

// Returns count if it is finite and at most limit; else throws InputError
// "<what> would need <count>, more than the <limit> allowed (<cause>)".
inline double requireDerivedSize(double count, double limit, const std::string& what, const std::string& cause) {
  if (std::isfinite(count) && count <= limit) return count;
  throw InputError(what + " would need " + (std::isfinite(count) ? formatWith("%.3g", count) : std::string("more than 1e308")) +
                   ", more than the " + formatWith("%.3g", limit) + " allowed (" + cause + ")");
}

}  // namespace swarm

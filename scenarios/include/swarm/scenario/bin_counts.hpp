// A parameter that cuts the grid into bins (control/bins.hpp): "auto", "B" or "BxC", held as two
// ints of a section (0 = auto). The evaluation's metric-bins and the Markov laws' markov-bins.
#pragma once

#include <swarm/control/grid.hpp>
#include <swarm/scenario/config.hpp>

#include <string>
#include <utility>

namespace swarm::scenario {

// The bins on a grid: the counts as given, or for 0 (auto) the largest divisor of that side's cells
// up to 8 (8 x 8 on the paper's 64 x 64).
std::pair<int, int> resolveBinCounts(int bins_x, int bins_y, const control::Grid& grid);

// InputError unless the bins divide the grid: "<name> = BxC: the bins must divide the grid (NxM
// cells) ...". Their masses are whole cells.
void checkBinCountsDivide(const std::string& name, int bins_x, int bins_y, const control::Grid& grid);

template <class P>
ParameterSpec binCountsParameter(std::string name, std::string help, int P::*bins_x, int P::*bins_y) {
  ParameterSpec spec;
  spec.name = std::move(name);
  spec.help = std::move(help) + ": auto (the largest divisor of each side's cells up to 8), B or BxC; they must divide the grid";
  spec.allowed = "auto, B or BxC with integers in [1, 4096]";
  spec.parse = [allowed = spec.allowed, bins_x, bins_y](ScenarioConfig& c, const std::string& text) {
    P& p = c.params<P>();
    if (trim(text) == "auto") {
      p.*bins_x = p.*bins_y = 0;
      return;
    }
    std::tie(p.*bins_x, p.*bins_y) = parseIntegerPair(text, 1, 4096, allowed);
  };
  spec.format = [bins_x, bins_y](const ScenarioConfig& c) {
    const P& p = c.params<P>();
    if (p.*bins_x == 0) return quoteToml("auto");
    return quoteToml(std::to_string(p.*bins_x) + "x" + std::to_string(p.*bins_y));
  };
  return spec;
}

}  // namespace swarm::scenario

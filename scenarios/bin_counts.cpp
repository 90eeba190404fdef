#include <swarm/scenario/bin_counts.hpp>

#include <swarm/common/types.hpp>

namespace swarm::scenario {

std::pair<int, int> resolveBinCounts(int bins_x, int bins_y, const control::Grid& grid) {
  const auto automatic = [](int cells) {
    for (int b = 8; b > 1; --b)
      if (cells % b == 0) return b;
    return 1;
  };
  return {bins_x > 0 ? bins_x : automatic(grid.nx), bins_y > 0 ? bins_y : automatic(grid.ny)};
}

void checkBinCountsDivide(const std::string& name, int bins_x, int bins_y, const control::Grid& grid) {
  const auto [bx, by] = resolveBinCounts(bins_x, bins_y, grid);
  if (grid.nx % bx != 0 || grid.ny % by != 0)
    throw InputError(name + " = " + std::to_string(bx) + "x" + std::to_string(by) + ": the bins must divide the grid (" +
                     std::to_string(grid.nx) + "x" + std::to_string(grid.ny) +
                     " cells); choose divisors of each side, or auto");
}

}  // namespace swarm::scenario

// The density kernel section, shared by the estimators built on the reflected KDE.
#include <swarm/scenario/parts/density_kernel.hpp>

#include <algorithm>

namespace swarm::scenario {

namespace {
// The bandwidths the reflected grid KDE estimates well: below a quarter cell the kernels fall
// between cell centres (the mass column drops towards the 1e-12 floor); above a quarter of the
// arena's smaller side the three images no longer hold the kernel's mass.
constexpr double kMinBandwidthOverCell = 0.25;
constexpr double kMaxBandwidthOverSide = 0.25;
}  // namespace

void checkCentralBandwidth(const SectionCheck& check) {
  const double h = check.params<DensityKernelParams>().bandwidth_m;
  const ModelSpec& m = check.model;
  std::vector<std::string>& warnings = check.warnings;
  const double cell = std::min(m.grid.dx(), m.grid.dy());
  const double side = std::min(m.arena.width_m, m.arena.height_m);
  const double lo = kMinBandwidthOverCell * cell, hi = kMaxBandwidthOverSide * side;
  const std::string range = "with this grid and arena the bandwidth must lie in [" + formatDouble(lo) + ", " +
                            formatDouble(hi) + "] m";
  if (h < lo)
    throw InputError("bandwidth = " + formatDouble(h) + " m is less than a quarter of a grid cell (" + formatDouble(cell) +
                     " m): the kernels fall between the cell centres and the estimate loses the swarm; " + range +
                     " (or use a finer grid)");
  if (h > hi)
    throw InputError("bandwidth = " + formatDouble(h) + " m is more than a quarter of the arena's smaller side (" +
                     formatDouble(side) + " m): the kernel reaches past its reflection at the far wall and the "
                     "estimate loses mass; " + range);
  if (h < cell)
    warnings.push_back("bandwidth = " + formatDouble(h) + " m is smaller than one grid cell (" + formatDouble(cell) +
                       " m): the density estimate will be spiky");
}

control::KernelDensityEstimator makeCentralKde(const DensityKernelParams& kernel, const SimulationModel& model) {
  return control::KernelDensityEstimator(model.grid, kernel.bandwidth_m, model.robots,
                                         control::KdeOptions{kernel.method, 4});
}

void registerDensityKernelSection(PartRegistry& registry) {
  SectionRegistration section;
  section.heading = "density kernel (estimators kde, density-filter, consensus, local-kde)";
  section.params<DensityKernelParams>()
      .number("bandwidth", "m", "KDE bandwidth h", &DensityKernelParams::bandwidth_m, Range::positive())
      .option("kde-method",
              "auto: truncated for small N, binned where cheaper and accurate; truncated: per robot, "
              "kernels cut at 6 h; binned: cloud-in-cell bins then the kernel (docs/performance.md)",
              &DensityKernelParams::method, "method",
              {{"auto", control::KdeMethod::Auto},
               {"truncated", control::KdeMethod::Truncated},
               {"binned", control::KdeMethod::Binned}});
  registry.add(std::move(section));
}

}  // namespace swarm::scenario

// The density kernel section, shared by the estimators built on the reflected KDE.
#include <swarm/scenario/parts/density_kernel.hpp>

#include <swarm/common/format.hpp>

#include <algorithm>

namespace swarm::scenario {

void checkCentralBandwidth(const SectionCheck& check) {
  checkBandwidth(check.params<DensityKernelParams>().bandwidth_m, "bandwidth", check.model, &check.warnings);
}

control::KernelDensityEstimator makeCentralKde(const DensityKernelParams& kernel, const SimulationModel& model) {
  return control::KernelDensityEstimator(model.grid, kernel.bandwidth_m, model.robots,
                                         control::KdeOptions{kernel.method, 4});
}

namespace {

// The bandwidths the reflected grid KDE estimates well: below a quarter cell the kernels fall
// between cell centres (the mass column drops towards the 1e-12 floor); above a quarter of the
// arena's smaller side the three images no longer hold the kernel's mass.
constexpr double kMinBandwidthOverCell = 0.25;
constexpr double kMaxBandwidthOverSide = 0.25;

}  // namespace

void checkBandwidth(double h, const std::string& parameter, const ModelSpec& m, std::vector<std::string>* warnings) {
  const double cell = std::max(m.grid.dx(), m.grid.dy());
  const double side = std::min(m.arena.width_m, m.arena.height_m);
  const double lo = kMinBandwidthOverCell * cell, hi = kMaxBandwidthOverSide * side;
  const std::string cells = "the grid's cells are " + formatNumber(m.grid.dx()) + " m x " + formatNumber(m.grid.dy()) + " m";
  const std::string range = lo <= hi ? "with this grid and arena it must lie in [" + formatDouble(lo) + ", " + formatDouble(hi) + "] m"
                                     : "no bandwidth works with this grid and arena (a quarter of the larger cell side, " +
                                           formatDouble(lo) + " m, exceeds a quarter of the arena's smaller side, " +
                                           formatDouble(hi) + " m): use more cells along the longer side (grid GxH)";
  if (h < lo)
    throw InputError(parameter + " = " + formatDouble(h) + " m is less than a quarter of a grid cell's larger side (" +
                     cells + "): the kernels fall between the cell centres and the estimate loses the swarm; " + range +
                     (lo <= hi ? " (or use a finer grid)" : ""));
  if (h > hi)
    throw InputError(parameter + " = " + formatDouble(h) + " m is more than a quarter of the arena's smaller side (" +
                     formatDouble(side) + " m): the kernel reaches past its reflection at the far wall and the "
                     "estimate loses mass; " + range);
  if (warnings != nullptr && h < cell)
    warnings->push_back(parameter + " = " + formatDouble(h) + " m is smaller than one grid cell (" + cells +
                        "): the density estimate will be spiky");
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

// estimator kde: the central supervisor's Gaussian kernel density estimate with reflection at the
// walls (control/kde.hpp), by any of its methods.
#include <swarm/control/kde.hpp>
#include <swarm/scenario/builtin_parts.hpp>
#include <swarm/scenario/registry.hpp>
#include <swarm/scenario/simulation.hpp>

#include <algorithm>
#include <memory>

namespace swarm::scenario {
namespace {

// The bandwidths the reflected grid KDE estimates well: below a quarter cell the kernels fall
// between cell centres (the mass column drops towards the 1e-12 floor); above a quarter of the
// arena's smaller side the three images no longer hold the kernel's mass.
constexpr double kMinBandwidthOverCell = 0.25;
constexpr double kMaxBandwidthOverSide = 0.25;

class KdeEstimator final : public DensityEstimator {
 public:
  KdeEstimator(const control::Grid& grid, const KdeParams& params, int robots)
      : kde_(grid, params.bandwidth_m, robots, control::KdeOptions{params.method, 4}) {}

  void estimate(const EstimatorInput& input, EstimatorOutput& output) override {
    kde_.estimate(input.swarm.positions_m, output.p_hat, input.counted);
  }
  const control::KernelDensityEstimator* centralKde() const override { return &kde_; }

 private:
  control::KernelDensityEstimator kde_;
};

}  // namespace

void registerKdeEstimator(PartRegistry& registry) {
  EstimatorRegistration r;
  r.name = "kde";
  r.description = "Gaussian KDE of every robot on the grid, reflected at the walls (a central supervisor)";
  r.params<KdeParams>()
      .number("bandwidth", "m", "KDE bandwidth h", &KdeParams::bandwidth_m, Range::positive())
      .option("kde-method",
              "auto: truncated for small N, binned where cheaper and accurate; truncated: per robot, "
              "kernels cut at 6 h; binned: cloud-in-cell bins then the kernel (docs/performance.md)",
              &KdeParams::method, "method",
              {{"auto", control::KdeMethod::Auto},
               {"truncated", control::KdeMethod::Truncated},
               {"binned", control::KdeMethod::Binned}});
  r.validate = [](const ScenarioConfig& c, std::vector<std::string>& warnings) {
    const double h = c.params<KdeParams>().bandwidth_m;
    const double cell = std::min(c.arena_width_m / c.grid_nx, c.arena_height_m / c.grid_ny);
    const double side = std::min(c.arena_width_m, c.arena_height_m);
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
  };
  r.build = [](const PartBuildContext& context) {
    return std::make_unique<KdeEstimator>(context.model.grid, context.config.params<KdeParams>(),
                                          context.config.robots);
  };
  registry.add(std::move(r));
}

}  // namespace swarm::scenario

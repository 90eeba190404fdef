// estimator kde: the central supervisor's Gaussian kernel density estimate with reflection at the
// walls (control/kde.hpp), by any of its methods.
#include <swarm/control/kde.hpp>
#include <swarm/scenario/parts/density_kernel.hpp>
#include <swarm/scenario/registry.hpp>

#include <memory>

namespace swarm::scenario {
namespace {

class KdeEstimator final : public DensityEstimator {
 public:
  KdeEstimator(const DensityKernelParams& kernel, const SimulationModel& model) : kde_(makeCentralKde(kernel, model)) {}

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
  r.reads<DensityKernelParams>();
  r.validate = checkCentralBandwidth;
  r.build = [](const PartBuildContext& context) {
    return std::make_unique<KdeEstimator>(context.params<DensityKernelParams>(), context.model);
  };
  registry.add(std::move(r));
}

}  // namespace swarm::scenario

// estimator density-filter: the mean-field density filter (Zheng, Han & Lin, arXiv 2009.05366;
// control/density_filter.hpp). Each period it integrates the Fokker-Planck equation
//   dp/dt = -div(p v) + sigma Laplacian(p)
// over dt under the field the robots followed in the period that just ended (the law's vx, vy,
// limited to max-speed as the robots' commands were), then relaxes toward the central KDE of the
// robots (the density kernel section) at filter-gain. The first estimate is that KDE itself. A law
// without a field (markov, assignment, field-diffusion) leaves v = 0: the model is diffusion alone.
// p_hat is the filter's state blurred at the KDE's bandwidth and mixed with 1e-9 of the uniform
// density (> 0 everywhere). The blur is what the KDE does to the robots: the law then sees no
// grid-scale structure in the state. Unblurred, the paper's law held for a period on a state of
// cells is the explicit scheme of alpha Laplacian(p - p*) with alpha dt / dx^2 = 2.5 on the paper's
// grid, far above its 1/4 limit: the grid's checkerboard mode grows (docs/baselines.md).
#include <swarm/control/blur.hpp>
#include <swarm/control/density_filter.hpp>
#include <swarm/scenario/outputs.hpp>
#include <swarm/scenario/parts/density_kernel.hpp>
#include <swarm/scenario/registry.hpp>

#include <cmath>
#include <memory>

namespace swarm::scenario {
namespace {

constexpr double kUniformShare = 1e-9;

struct DensityFilterPartParams {
  double gain_per_s = 1.0;
};

class DensityFilterEstimator final : public DensityEstimator {
 public:
  DensityFilterEstimator(const DensityKernelParams& kernel, const SimulationModel& m, double gain_per_s)
      : kde_(makeCentralKde(kernel, m)),
        filter_(m.grid, control::DensityFilterParams{m.sigma_m2_per_s, gain_per_s, m.speed_limit_m_per_s, 0.9, 10000}),
        view_(m.grid, kernel.bandwidth_m),
        observation_(m.grid.zeros()),
        uniform_per_m2_(1.0 / (m.arena.width_m * m.arena.height_m)) {}

  void estimate(const EstimatorInput& input, EstimatorOutput& output) override {
    kde_.estimate(input.swarm.positions_m, observation_, input.counted);
    if (!started_) {
      filter_.reset(observation_);
      started_ = true;
    } else {
      substeps_ += filter_.predict(*input.vx_m_per_s, *input.vy_m_per_s, input.dt_s);
      filter_.correct(observation_, input.dt_s);
      ++periods_;
    }
    output.p_hat = filter_.estimate();
    view_.apply(output.p_hat);
    output.p_hat = (1.0 - kUniformShare) * output.p_hat.array() + kUniformShare * uniform_per_m2_;
  }

  void writeSummary(JsonObject& summary, const RunHistory&) const override {
    JsonObject f;
    f.add("gain_per_s", filter_.params().gain_per_s)
        .add("sigma_m2_per_s", filter_.params().sigma_m2_per_s)
        .add("max_speed_m_per_s", filter_.params().max_speed_m_per_s)
        .add("observation_bandwidth_m", kde_.bandwidth())
        .add("substeps_per_period_mean", periods_ > 0 ? static_cast<double>(substeps_) / static_cast<double>(periods_) : 0.0);
    summary.add("density_filter", f);
  }

 private:
  control::KernelDensityEstimator kde_;
  control::MeanFieldDensityFilter filter_;
  control::ReflectingBlur view_;
  GridField observation_;
  double uniform_per_m2_;
  bool started_ = false;
  std::int64_t substeps_ = 0, periods_ = 0;
};

}  // namespace

void registerDensityFilter(PartRegistry& registry) {
  EstimatorRegistration r;
  r.name = "density-filter";
  r.description =
      "mean-field density filter (Zheng, Han & Lin, arXiv 2009.05366): the Fokker-Planck model under the law's field, "
      "corrected toward the central KDE";
  r.reads<DensityKernelParams>();
  r.params<DensityFilterPartParams>().number(
      "filter-gain", "1/s", "k: the estimate relaxes toward the KDE observation as dp/dt = k (q - p) (0: the model alone)",
      &DensityFilterPartParams::gain_per_s, Range::nonNegative());
  r.validate = [](const SectionCheck& check) {
    checkCentralBandwidth(check);
    if (!std::isfinite(check.model.max_speed_m_per_s))
      throw InputError("estimator density-filter needs a finite max-speed (now inf): its model limits the field as "
                       "the robots' commands are, and an unlimited field would need unbounded substeps");
  };
  r.build = [](const PartBuildContext& context) {
    return std::make_unique<DensityFilterEstimator>(context.params<DensityKernelParams>(), context.model,
                                                    context.params<DensityFilterPartParams>().gain_per_s);
  };
  registry.add(std::move(r));
}

}  // namespace swarm::scenario

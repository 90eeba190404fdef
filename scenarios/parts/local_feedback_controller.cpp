// controller feedback-local: the paper's law evaluated by each robot from its *own* estimate, at its
// own position (with a distributed estimator, docs/distributed.md); there is no global field:
//   v_i = -( alpha grad(p_i - p_star) - sigma grad p_i ) / p_i   at x_i,
// p_i robot i's cosine series divided by its mass, and floored at target-floor / area (a truncated
// series can dip below zero where the estimate is thin). p_star and its gradient are read
// bilinearly from the grid the target is given on (every robot knows the target).
#include <swarm/common/parallel.hpp>
#include <swarm/control/feedback_field.hpp>
#include <swarm/scenario/parts/paper_field.hpp>
#include <swarm/scenario/registry.hpp>

#include <algorithm>
#include <memory>

namespace swarm::scenario {
namespace {

class LocalFeedbackController final : public Controller {
 public:
  LocalFeedbackController(const control::Grid& grid, double alpha_m2_per_s, double floor_per_m2)
      : alpha_m2_per_s_(alpha_m2_per_s), floor_per_m2_(floor_per_m2), star_dx_(grid.zeros()), star_dy_(grid.zeros()) {}

  void compute(const ControlInput& in, ControlOutput& out, StageTimer& /*timer*/) override {
    const control::CosineBasis& basis = *in.local.basis;
    control::computeGradient(in.grid, in.p_star, star_dx_, star_dy_);  // the target may move
    const PointArray& x = in.swarm.positions_m;
    PointArray& v = out.velocity_targets_m_per_s;
    const Eigen::Index n = x.rows();
    const double alpha = alpha_m2_per_s_, sigma = in.sigma_m2_per_s;
    const int chunks = chunkCount(n, 256, 256);
    defaultThreadPool().run(chunks, [&](int chunk) {
      for (Eigen::Index i = n * chunk / chunks; i < n * (chunk + 1) / chunks; ++i) {
        const double* own = in.local.coefficients.row(i).data();
        double p = 0.0, px = 0.0, py = 0.0;
        basis.evaluate(own, x(i, 0), x(i, 1), p, px, py);
        const double mass = basis.mass(own);
        p = std::max(p / mass, floor_per_m2_);
        px /= mass;
        py /= mass;
        const double sx = control::sampleBilinear(in.grid, star_dx_, x(i, 0), x(i, 1));
        const double sy = control::sampleBilinear(in.grid, star_dy_, x(i, 0), x(i, 1));
        v(i, 0) = -(alpha * (px - sx) - sigma * px) / p;
        v(i, 1) = -(alpha * (py - sy) - sigma * py) / p;
      }
    });
  }

 private:
  double alpha_m2_per_s_, floor_per_m2_;
  GridField star_dx_, star_dy_;
};

}  // namespace

void registerLocalFeedbackController(PartRegistry& registry) {
  ControllerRegistration r;
  r.name = "feedback-local";
  r.description = "the paper's law from each robot's own estimate at its own position (alpha of the paper law section)";
  r.traits.knowledge = RobotKnowledge::OwnEstimate;
  r.reads<PaperLawParams>();
  r.build = [](const PartBuildContext& context) {
    const SimulationModel& m = context.model;
    return std::make_unique<LocalFeedbackController>(m.grid, context.params<PaperLawParams>().alpha_m2_per_s,
                                                     m.target_floor_fraction / (m.arena.width_m * m.arena.height_m));
  };
  registry.add(std::move(r));
}

}  // namespace swarm::scenario

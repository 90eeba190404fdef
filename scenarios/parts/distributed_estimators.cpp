// estimators consensus and local-kde: every robot estimates the density from its neighbours only
// (docs/distributed.md). A robot hears the robots within comm-radius (minus lost links, minus links
// an obstacle blocks with comm-line-of-sight); its estimate is a Neumann cosine series (the
// reflected KDE is exact in that basis).
//   consensus: dynamic average consensus (Zheng & Lin, arXiv:2009.05366; Zheng, Han & Lin,
//     arXiv:2106.05318): a robot starts from its own kernel a_i; each period it adds the change of
//     its own kernel, x_i += a_i(t) - a_i(t - dt), then runs comm-rounds rounds of
//     x_i += sum_j w_ij (x_j - x_i), so every x_i tracks the mean of the kernels, the central KDE.
//   local-kde: the naive baseline, robot i's estimate is the KDE of the robots it hears (and itself).
// p_hat stays the central KDE (estimator kde, same bandwidth), computed for evaluation only.
#include <swarm/common/format.hpp>
#include <swarm/common/parallel.hpp>
#include <swarm/control/comm_graph.hpp>
#include <swarm/control/cosine_basis.hpp>
#include <swarm/control/kde.hpp>
#include <swarm/engine/world_description.hpp>
#include <swarm/scenario/outputs.hpp>
#include <swarm/scenario/parts/density_kernel.hpp>
#include <swarm/scenario/registry.hpp>

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>

namespace swarm::scenario {
namespace {

// The communication section, shared by consensus and local-kde: the communication model and the
// representation of each robot's own estimate (docs/distributed.md).
struct CommParams {
  double radius_m = 0.1;         // a robot hears the robots within this distance
  double loss = 0.0;             // probability that a link is down for one round, [0, 1)
  int rounds = 1;                // consensus rounds per control period
  bool line_of_sight = false;    // obstacles block the links that cross them
  double uniform_step = 0.0;     // uniform consensus weight; 0 = Metropolis weights
  double mode_tolerance = 0.05;  // cosine modes kept: Gaussian damping >= this
};

constexpr std::uint64_t kLinkLossStream = 0x6c696e6b6cull;  // "linkl"

// Neighbour capacity reserved per robot, so that a graph denser than any seen is the only thing that
// allocates: twice the degree at the target's peak density (robots gather there), at most what
// discs of the smallest radius can pack within reach.
int expectedMaxDegree(const CommParams& p, const SimulationModel& m) {
  const double r = m.radius_m.minCoeff();
  const bool bodies = m.plant_traits.bodies;
  const double packed = 0.9069 * (p.radius_m + r) * (p.radius_m + r) / (r * r);
  const double at_peak = 2.0 * m.p_star.maxCoeff() * m.robots * std::numbers::pi * p.radius_m * p.radius_m;
  return static_cast<int>(std::min<double>(m.robots, std::max(bodies ? std::min(packed, at_peak) : at_peak, 16.0)));
}

class DistributedEstimator final : public DensityEstimator {
 public:
  enum class Scheme { Consensus, Neighbourhood };

  DistributedEstimator(const PartBuildContext& context, Scheme scheme)
      : scheme_(scheme),
        params_(context.params<CommParams>()),
        model_(context.model),
        basis_(model_.arena.width_m, model_.arena.height_m, context.params<DensityKernelParams>().bandwidth_m,
               params_.mode_tolerance),
        graph_(model_.arena.width_m, model_.arena.height_m, params_.radius_m, model_.robots,
               expectedMaxDegree(params_, model_)),
        central_(makeCentralKde(context.params<DensityKernelParams>(), model_)) {
    const int n = model_.robots;
    options_.weights = params_.uniform_step > 0.0 ? control::ConsensusWeights::Uniform : control::ConsensusWeights::Metropolis;
    options_.step = params_.uniform_step;
    options_.loss = params_.loss;
    options_.seed = context.streamSeed(kLinkLossStream);
    // Rows padded with zero columns to whole blocks of the consensus product (they stay zero).
    columns_ = (basis_.size() + control::kConsensusColumnBlock - 1) / control::kConsensusColumnBlock *
               control::kConsensusColumnBlock;
    if (scheme_ == Scheme::Neighbourhood) next_ = control::CoefficientMatrix::Zero(n, columns_);
    const std::size_t links = static_cast<std::size_t>(n) * static_cast<std::size_t>(expectedMaxDegree(params_, context.model));
    scratch_.weights.reserve(links);
    scratch_.keep.reserve(static_cast<std::size_t>(n));
    scratch_.block.reserve(2 * static_cast<std::size_t>(n) * control::kConsensusColumnBlock);
    previous_positions_m_ = PointArray::Zero(n, 2);
    was_counted_.assign(static_cast<std::size_t>(n), 1);
    central_coefficients_.assign(static_cast<std::size_t>(basis_.size()), 0.0);
    if (params_.line_of_sight && !model_.world.obstacles.empty())
      blocked_ = [this](int i, int j) {
        const PointArray& x = *positions_;
        return engine::segmentMeetsAnyObstacle(model_.world, x.row(i).transpose(), x.row(j).transpose());
      };
    if (context.initial != nullptr) {  // the graph the robots start on
      positions_ = &context.initial->positions_m;
      graph_.build(*positions_, blocked_ ? &blocked_ : nullptr);
      if (graph_.stats().components > 1)
        context.warnings.push_back("comm-radius = " + formatNumber(params_.radius_m) + " m: the communication graph starts in " +
                                   std::to_string(graph_.stats().components) +
                                   " components; robots in different ones never share what they know");
      checkStep(true);
    }
  }

  const control::CommGraph* communicationGraph() const override { return &graph_; }

  void estimate(const EstimatorInput& input, EstimatorOutput& output) override {
    const PointArray& x = input.swarm.positions_m;
    const int n = static_cast<int>(x.rows());
    central_.estimate(x, output.p_hat, input.counted);  // the yardstick, not what robots know
    positions_ = &x;
    graph_.build(x, blocked_ ? &blocked_ : nullptr);
    checkStep(false);
    control::CoefficientMatrix& estimates = output.local.coefficients;
    const auto counted = [&](int i) { return input.counted == nullptr || (*input.counted)[static_cast<std::size_t>(i)] != 0; };
    messages_ = 0;
    delivered_ = 0;
    if (scheme_ == Scheme::Neighbourhood) {
      // next_ holds every robot's own kernel; the estimate is the mean of those heard.
      forRobots(n, [&](int i) { basis_.kernelCoefficients(x(i, 0), x(i, 1), next_.row(i).data()); });
      if (estimates.rows() != n) estimates = control::CoefficientMatrix::Zero(n, columns_);  // construction only
      delivered_ = control::neighbourhoodMean(graph_, options_, round_++, next_, input.counted, estimates);
      messages_ = n;
    } else {
      if (estimates.rows() != n) {  // construction: each robot starts from its own kernel
        estimates = control::CoefficientMatrix::Zero(n, columns_);
        forRobots(n, [&](int i) {
          if (counted(i)) basis_.kernelCoefficients(x(i, 0), x(i, 1), estimates.row(i).data());
          was_counted_[static_cast<std::size_t>(i)] = counted(i) ? 1 : 0;
        });
      } else {  // tracking: add the change of the robot's own kernel
        forRobots(n, [&](int i) {
          double* row = estimates.row(i).data();
          const bool was = was_counted_[static_cast<std::size_t>(i)] != 0;
          if (was && counted(i))
            basis_.addKernelChange(previous_positions_m_(i, 0), previous_positions_m_(i, 1), x(i, 0), x(i, 1), row);
          else if (was)
            basis_.addKernelCoefficients(previous_positions_m_(i, 0), previous_positions_m_(i, 1), -1.0, row);
          else if (counted(i))
            basis_.addKernelCoefficients(x(i, 0), x(i, 1), 1.0, row);
          was_counted_[static_cast<std::size_t>(i)] = counted(i) ? 1 : 0;
        });
      }
      for (int r = 0; r < params_.rounds; ++r) delivered_ += control::consensusRound(graph_, options_, round_++, estimates, scratch_);
      messages_ = static_cast<std::int64_t>(n) * params_.rounds;
    }
    previous_positions_m_ = x;
    counted_ = input.counted;
    output.local.basis = &basis_;
    local_ = &output.local;
  }

  std::vector<std::string> metricColumns() const override {
    return {"disagreement_mean", "disagreement_max", "messages", "bytes", "degree_mean", "degree_min", "degree_max",
            "components"};
  }

  // The L2 distance of each robot's normalised estimate to the central estimate in the same basis
  // (the mean kernel of the counted robots), by Parseval: O(N M).
  void metricValues(double* values) const override {
    const PointArray& x = previous_positions_m_;
    const int n = static_cast<int>(x.rows());
    std::fill(central_coefficients_.begin(), central_coefficients_.end(), 0.0);
    int counted = 0;
    for (int i = 0; i < n; ++i)
      if (counted_ == nullptr || (*counted_)[static_cast<std::size_t>(i)] != 0) {
        basis_.addKernelCoefficients(x(i, 0), x(i, 1), 1.0, central_coefficients_.data());
        ++counted;
      }
    double sum = 0.0, max = 0.0;
    for (int i = 0; i < n && counted > 0; ++i) {
      const double d = std::sqrt(basis_.normalisedL2DistanceSquared(local_->coefficients.row(i).data(),
                                                                   central_coefficients_.data()));
      sum += d;
      max = std::max(max, d);
    }
    const control::CommGraphStats& g = graph_.stats();
    values[0] = n > 0 ? sum / n : 0.0;
    values[1] = max;
    values[2] = static_cast<double>(messages_);
    values[3] = static_cast<double>(messages_) * basis_.size() * static_cast<double>(sizeof(double));
    values[4] = g.degree_mean;
    values[5] = g.degree_min;
    values[6] = g.degree_max;
    values[7] = g.components;
  }

  void writeSummary(JsonObject& summary, const RunHistory&) const override {
    JsonObject d;
    d.add("scheme", scheme_ == Scheme::Consensus ? "consensus" : "local-kde")
        .add("modes", basis_.size())
        .add("bytes_per_message", static_cast<std::int64_t>(basis_.size() * sizeof(double)))
        .add("state_bytes_per_robot",
             static_cast<std::int64_t>((scheme_ == Scheme::Consensus ? 1 : 2) * columns_ * sizeof(double)))
        .add("components_final", graph_.stats().components)
        .add("degree_mean_final", graph_.stats().degree_mean);
    summary.add("distributed", d);
  }

 private:
  template <class F>
  void forRobots(int n, F&& f) {
    const int chunks = chunkCount(n, 256, 256);
    defaultThreadPool().run(chunks, [&](int chunk) {
      for (int i = static_cast<int>(static_cast<std::int64_t>(n) * chunk / chunks);
           i < static_cast<int>(static_cast<std::int64_t>(n) * (chunk + 1) / chunks); ++i)
        f(i);
    });
  }

  // Uniform weights are stable while step < 1 / max degree (Gershgorin); the degree can grow as
  // the swarm gathers, so this holds every period.
  void checkStep(bool at_start) const {
    if (options_.weights != control::ConsensusWeights::Uniform) return;
    const int d = graph_.maxDegree();
    if (options_.step * d < 1.0) return;
    const std::string message = "consensus-step = " + formatNumber(options_.step) + " is unstable for the graph's maximum degree " +
                                std::to_string(d) + (at_start ? " at the start" : " reached during the run") +
                                ": it must be below 1 / " + std::to_string(d) + " = " + formatNumber(1.0 / d) +
                                " (or 0 for Metropolis weights, stable on any graph)";
    if (at_start) throw InputError(message);
    throw std::runtime_error(message);
  }

  Scheme scheme_;
  CommParams params_;
  const SimulationModel& model_;
  control::CosineBasis basis_;
  int columns_ = 0;  // basis_.size() rounded up to whole consensus blocks
  control::CommGraph graph_;
  control::ConsensusOptions options_;
  control::ConsensusScratch scratch_;
  control::KernelDensityEstimator central_;
  control::CoefficientMatrix next_;  // local-kde: every robot's own kernel
  PointArray previous_positions_m_;
  std::vector<unsigned char> was_counted_;
  std::function<bool(int, int)> blocked_;
  const PointArray* positions_ = nullptr;
  const std::vector<unsigned char>* counted_ = nullptr;
  const LocalEstimates* local_ = nullptr;
  std::uint64_t round_ = 0;
  std::int64_t messages_ = 0, delivered_ = 0;
  mutable std::vector<double> central_coefficients_;
};

void validateComm(const SectionCheck& check) {
  const CommParams& p = check.params<CommParams>();
  const engine::Arena& arena = check.model.arena;
  const double diagonal = std::hypot(arena.width_m, arena.height_m);
  if (p.radius_m > diagonal)
    throw InputError("comm-radius = " + formatNumber(p.radius_m) + " m: must be at most the arena diagonal (" +
                     formatNumber(diagonal) + " m); allowed: > 0 and <= " + formatNumber(diagonal));
  // The kernel and the basis are checked now, so --print-config and a sweep's pre-check refuse a
  // bandwidth they cannot hold, and robots' own estimates that would not fit in memory.
  const double h = check.params<DensityKernelParams>().bandwidth_m;
  checkBandwidth(h, "bandwidth", check.model, &check.warnings);
  const control::CosineBasis basis(arena.width_m, arena.height_m, h, p.mode_tolerance);
  const double columns = std::ceil(basis.size() / static_cast<double>(control::kConsensusColumnBlock)) *
                         control::kConsensusColumnBlock;
  checkMemory("each robot's own estimate (" + std::to_string(check.model.robots) + " robots x " +
                  formatNumber(columns) + " cosine modes, consensus-modes = " + formatNumber(p.mode_tolerance) + ")",
              2.0 * 8.0 * columns * check.model.robots);
}

}  // namespace

void registerDistributedEstimators(PartRegistry& registry) {
  SectionRegistration comm;
  comm.heading = "communication (estimators consensus, local-kde)";
  using P = CommParams;
  comm.params<P>()
      .number("comm-radius", "m", "a robot hears the robots within this distance", &P::radius_m, Range::positive())
      .number("comm-loss", "", "probability that a link is down for one consensus round (both ways)", &P::loss,
              Range{0, 1, false, true, false})
      .integer("comm-rounds", "", "consensus rounds per control period", &P::rounds, 1, 1000)
      .flag("comm-line-of-sight", "obstacles block the links that cross them", &P::line_of_sight)
      .number("consensus-step", "", "uniform consensus weight (stable below 1 / max degree); 0 = Metropolis weights",
              &P::uniform_step, Range{0, 1, false, true, false})
      .number("consensus-modes", "",
              "cosine modes kept: those whose Gaussian damping is at least this (memory N x about "
              "ln(1/x) W H / (2 pi h^2) x 16 bytes)",
              &P::mode_tolerance, Range{0, 1, true, true, false});
  registry.add(std::move(comm));

  // Robots estimate from their neighbours; p_hat is the central KDE, kept for evaluation only.
  const EstimatorTraits local_estimates{true, true};
  EstimatorRegistration consensus;
  consensus.name = "consensus";
  consensus.description = "each robot tracks the KDE by dynamic average consensus with the robots it hears";
  consensus.traits = local_estimates;
  consensus.reads<CommParams>().reads<DensityKernelParams>();
  consensus.validate = validateComm;
  consensus.build = [](const PartBuildContext& context) {
    return std::make_unique<DistributedEstimator>(context, DistributedEstimator::Scheme::Consensus);
  };
  registry.add(std::move(consensus));

  EstimatorRegistration local;
  local.name = "local-kde";
  local.description = "the naive baseline: each robot's KDE of the robots it hears";
  local.traits = local_estimates;
  local.reads<CommParams>().reads<DensityKernelParams>();
  local.validate = validateComm;
  local.build = [](const PartBuildContext& context) {
    return std::make_unique<DistributedEstimator>(context, DistributedEstimator::Scheme::Neighbourhood);
  };
  registry.add(std::move(local));
}

}  // namespace swarm::scenario

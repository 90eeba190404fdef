// controllers markov and psg-imc: probabilistic swarm guidance on bins (docs/baselines.md).
//   markov   Açıkmeşe & Bayard (ACC 2012): the Metropolis-Hastings chain M whose stationary
//            distribution is p*'s bin masses theta; a robot only knows its bin.
//   psg-imc  Bandyopadhyay, Chung & Hadaegh (IEEE T-RO 2017): M(g) = I + g (M - I), g = min(1, gain H),
//            H the Hellinger distance between the swarm's histogram and theta, so robots stop
//            moving as the swarm nears p*. The histogram is the supervisor's count of every robot's
//            bin, or where the estimator makes them the bin masses of each robot's own estimate (the
//            paper's consensus variant). (p_hat's bin masses would carry the KDE's smoothing across
//            the bin edges: a bias that keeps g from falling.)
// On robots: the chain steps every markov-period. A robot whose current bin is its goal bin draws
// the next bin from its row; a new bin gets a goal point uniform over its free cells, a kept bin
// keeps its point; a robot still on its way keeps its goal. Between steps it drives to its goal
// point (goal_driving.hpp). Each robot's draws come from its own stream, seeded by (seed, step,
// robot), so a run is the same for any thread count.
#include <swarm/common/parallel.hpp>
#include <swarm/control/bins.hpp>
#include <swarm/control/cosine_basis.hpp>
#include <swarm/control/markov_chain.hpp>
#include <swarm/control/psg_imc.hpp>
#include <swarm/scenario/bin_counts.hpp>
#include <swarm/scenario/outputs.hpp>
#include <swarm/scenario/parts/goal_driving.hpp>
#include <swarm/scenario/registry.hpp>

#include <cmath>
#include <memory>
#include <optional>

namespace swarm::scenario {
namespace {

constexpr std::uint64_t kMarkovStream = 0x6d61726b6f76ull;  // "markov"
constexpr int kSlemStateLimit = 1024;                       // a dense eigenproblem: 0.5 s at 1,024 states

struct MarkovParams {
  int bins_x = 0, bins_y = 0;  // 0 = auto
  double period_s = 0.5;
  double laziness = 0.0;
  control::BinAdjacency adjacency = control::BinAdjacency::Four;
};

struct PsgImcParams {
  double gain = 4.0;
};

class MarkovGuidance final : public Controller {
 public:
  MarkovGuidance(const SimulationModel& m, const MarkovParams& params, double approach_time_s,
                 std::optional<double> psg_gain, std::uint64_t seed)
      : params_(params),
        approach_time_s_(approach_time_s),
        psg_gain_(psg_gain),
        seed_(seed),
        duration_s_(m.duration_s),
        bins_(m.grid, resolveBinCounts(params.bins_x, params.bins_y, m.grid).first,
              resolveBinCounts(params.bins_x, params.bins_y, m.grid).second, m.obstacle_mask,
              control::BinOptions{params.adjacency, 0.0}),
        goal_free_bin_(static_cast<std::size_t>(m.robots), -1),
        goals_m_(m.robots, 2),
        chunks_(chunkCount(m.robots, 2048, 64)),
        chunk_transitions_(static_cast<std::size_t>(chunks_), 0),
        chunk_en_route_(static_cast<std::size_t>(chunks_), 0),
        responsive_count_(static_cast<std::size_t>(chunks_), 0),
        chunk_feedback_(static_cast<std::size_t>(chunks_), 0.0) {
    goals_m_.setZero();
    setTarget(m.p_star);
    const int count = chain_->states();
    if (count <= kSlemStateLimit) slem_ = chain_->secondLargestEigenvalueModulus();
    // A robot found in a blocked bin (placed at its edge, or pushed there) heads for the nearest free bin.
    nearest_free_.resize(static_cast<std::size_t>(bins_.binCount()));
    for (int b = 0; b < bins_.binCount(); ++b) {
      if (!bins_.blocked(b)) {
        nearest_free_[static_cast<std::size_t>(b)] = bins_.freeIndex(b);
        continue;
      }
      double best = INFINITY;
      for (int f = 0; f < bins_.freeBinCount(); ++f) {
        const double d = (bins_.binCenter(bins_.binOfFree(f)) - bins_.binCenter(b)).squaredNorm();
        if (d < best) best = d, nearest_free_[static_cast<std::size_t>(b)] = f;
      }
    }
  }

  void compute(const ControlInput& in, ControlOutput& out, StageTimer& /*timer*/) override {
    if (!(in.p_star.array() == target_.array()).all()) setTarget(in.p_star);  // a schedule moved p*
    const auto step = static_cast<std::int64_t>(std::floor(in.time_s / params_.period_s + 1e-9));
    if (step > last_step_) chainStep(in, step);
    driveToGoals(in.swarm.positions_m, goals_m_, approach_time_s_, in.responsive, out.velocity_targets_m_per_s);
  }

  std::vector<std::string> metricColumns() const override {
    if (psg_gain_) return {"bin_transitions_per_robot_s", "psg_feedback"};
    return {"bin_transitions_per_robot_s"};
  }
  void metricValues(double* values) const override {
    values[0] = last_rate_per_robot_s_;
    if (psg_gain_) values[1] = last_feedback_;
  }
  void writeSummary(JsonObject& summary, const RunHistory&) const override {
    JsonObject j;
    j.add("bins", std::to_string(bins_.binsX()) + "x" + std::to_string(bins_.binsY()))
        .add("free_bins", bins_.freeBinCount())
        .add("period_s", params_.period_s)
        .add("laziness", params_.laziness)
        .addRaw("slem", slem_ ? jsonNumber(*slem_) : "null")
        .add("chain_steps", chain_steps_)
        .add("transitions", transitions_)
        .add("transitions_per_robot_s", robot_seconds_ > 0 ? transitions_ / robot_seconds_ : 0.0)
        .add("transitions_per_robot_s_second_half",
             late_robot_seconds_ > 0 ? late_transitions_ / late_robot_seconds_ : 0.0)
        .add("en_route_fraction_final", last_en_route_fraction_);
    if (psg_gain_) j.add("feedback_gain", *psg_gain_).add("feedback_final", last_feedback_);
    summary.add(psg_gain_ ? "psg_imc" : "markov", j);
  }

 private:
  void setTarget(const GridField& p_star) {
    target_ = p_star;
    control::binMasses(bins_, p_star, target_masses_);
    Eigen::VectorXd theta;
    control::restrictToFreeBins(bins_, target_masses_, theta);
    chain_ = std::make_unique<control::BinMarkovChain>(bins_, theta, control::MarkovChainOptions{params_.laziness});
    if (psg_gain_) psg_ = std::make_unique<control::PsgImcChain>(*chain_, control::PsgImcOptions{*psg_gain_});
  }

  // Each robot's feedback factor g: the central histogram's for all, or each robot's own.
  void prepareFeedback(const ControlInput& in) {
    if (!in.local.empty()) {
      if (!series_masses_ || series_basis_ != in.local.basis) {
        series_masses_ = std::make_unique<control::CosineRectangleMasses>(*in.local.basis, bins_.binsX(), bins_.binsY());
        series_basis_ = in.local.basis;
        chunk_masses_.assign(static_cast<std::size_t>(chunks_), Eigen::VectorXd::Zero(bins_.binCount()));
      }
      return;
    }
    // The supervisor's histogram: every responsive robot's bin.
    const Eigen::Index counted = control::binHistogram(bins_, in.swarm.positions_m, estimate_masses_, in.responsive);
    central_feedback_ = counted > 0 ? psg_->feedbackFactor(control::hellingerDistance(estimate_masses_, target_masses_)) : 0.0;
  }

  double ownFeedback(const ControlInput& in, Eigen::Index i, Eigen::VectorXd& masses) const {
    series_masses_->masses(in.local.coefficients.row(i).data(), masses.data());
    // A truncated series can dip below zero; a blocked bin holds no target mass and is left out.
    for (int b = 0; b < bins_.binCount(); ++b) masses[b] = bins_.blocked(b) ? 0.0 : std::max(masses[b], 0.0);
    if (!(masses.sum() > 0.0)) return 1.0;  // an estimate with no mass on the free bins: far from p*
    return psg_->feedbackFactor(control::hellingerDistance(masses, target_masses_));
  }

  void chainStep(const ControlInput& in, std::int64_t step) {
    if (psg_gain_) prepareFeedback(in);
    const PointArray& x = in.swarm.positions_m;
    const Eigen::Index n = x.rows();
    const std::uint64_t step_seed = Rng::streamSeed(seed_, static_cast<std::uint64_t>(step));
    std::fill(chunk_transitions_.begin(), chunk_transitions_.end(), 0);
    std::fill(chunk_feedback_.begin(), chunk_feedback_.end(), 0.0);
    defaultThreadPool().run(chunks_, [&](int chunk) {
      std::int64_t moved = 0, travelling = 0, counted = 0;
      double feedback_sum = 0.0;
      for (Eigen::Index i = n * chunk / chunks_; i < n * (chunk + 1) / chunks_; ++i) {
        if (in.responsive && !(*in.responsive)[static_cast<std::size_t>(i)]) continue;
        ++counted;
        const int here = nearest_free_[static_cast<std::size_t>(bins_.binAt(x(i, 0), x(i, 1)))];
        int& goal = goal_free_bin_[static_cast<std::size_t>(i)];
        if (goal < 0) {  // the first step: the robot holds where it was placed
          goal = here;
          goals_m_(i, 0) = x(i, 0);
          goals_m_(i, 1) = x(i, 1);
        }
        if (goal != here) {
          ++travelling;
          continue;
        }
        Rng rng(Rng::streamSeed(step_seed, static_cast<std::uint64_t>(i)));
        const double u = rng.uniform();
        double g = 1.0;
        if (psg_) g = in.local.empty() ? central_feedback_ : ownFeedback(in, i, chunk_masses_[static_cast<std::size_t>(chunk)]);
        feedback_sum += g;
        const int next = psg_ ? psg_->sampleNext(here, g, u) : chain_->sampleNext(here, u);
        if (next == here) continue;
        ++moved;
        goal = next;
        const double u_cell = rng.uniform(), u_x = rng.uniform(), u_y = rng.uniform();
        const Vec2 point = bins_.uniformPointIn(bins_.binOfFree(next), u_cell, u_x, u_y);
        goals_m_(i, 0) = point.x();
        goals_m_(i, 1) = point.y();
      }
      chunk_transitions_[static_cast<std::size_t>(chunk)] = moved;
      chunk_en_route_[static_cast<std::size_t>(chunk)] = travelling;
      responsive_count_[static_cast<std::size_t>(chunk)] = counted;
      chunk_feedback_[static_cast<std::size_t>(chunk)] = feedback_sum;
    });
    std::int64_t moved = 0, travelling = 0, counted = 0;
    double feedback_sum = 0.0;
    for (int c = 0; c < chunks_; ++c) {
      moved += chunk_transitions_[static_cast<std::size_t>(c)];
      travelling += chunk_en_route_[static_cast<std::size_t>(c)];
      counted += responsive_count_[static_cast<std::size_t>(c)];
      feedback_sum += chunk_feedback_[static_cast<std::size_t>(c)];
    }
    const double robot_seconds = static_cast<double>(counted) * params_.period_s;
    last_rate_per_robot_s_ = robot_seconds > 0 ? static_cast<double>(moved) / robot_seconds : 0.0;
    last_en_route_fraction_ = counted > 0 ? static_cast<double>(travelling) / static_cast<double>(counted) : 0.0;
    const std::int64_t drawing = counted - travelling;
    if (psg_) last_feedback_ = drawing > 0 ? feedback_sum / static_cast<double>(drawing) : last_feedback_;
    transitions_ += static_cast<double>(moved);
    robot_seconds_ += robot_seconds;
    if (in.time_s >= 0.5 * duration_s_) late_transitions_ += static_cast<double>(moved), late_robot_seconds_ += robot_seconds;
    ++chain_steps_;
    last_step_ = step;
  }

  MarkovParams params_;
  double approach_time_s_;
  std::optional<double> psg_gain_;
  std::uint64_t seed_;
  double duration_s_;
  control::BinGrid bins_;
  GridField target_;
  Eigen::VectorXd target_masses_, estimate_masses_;
  std::unique_ptr<control::BinMarkovChain> chain_;
  std::unique_ptr<control::PsgImcChain> psg_;
  std::unique_ptr<control::CosineRectangleMasses> series_masses_;
  const control::CosineBasis* series_basis_ = nullptr;
  std::vector<int> nearest_free_;   // per bin: its free index, or the nearest free bin's
  std::vector<int> goal_free_bin_;  // per robot: free index of its goal bin (-1 before the first step)
  PointArray goals_m_;
  int chunks_;
  std::vector<std::int64_t> chunk_transitions_, chunk_en_route_, responsive_count_;
  std::vector<double> chunk_feedback_;
  std::vector<Eigen::VectorXd> chunk_masses_;
  std::optional<double> slem_;
  double central_feedback_ = 1.0;
  std::int64_t last_step_ = -1, chain_steps_ = 0;
  double transitions_ = 0.0, robot_seconds_ = 0.0, late_transitions_ = 0.0, late_robot_seconds_ = 0.0;
  double last_rate_per_robot_s_ = 0.0, last_en_route_fraction_ = 0.0, last_feedback_ = 1.0;
};

void checkMarkov(const SectionCheck& check) {
  const MarkovParams& p = check.params<MarkovParams>();
  checkBinCountsDivide("markov-bins", p.bins_x, p.bins_y, check.model.grid);
  if (p.period_s < check.model.dt_s * (1.0 - 1e-12))
    throw InputError("markov-period = " + formatDouble(p.period_s) + " s: below the control period dt = " +
                     formatDouble(check.model.dt_s) + " s (the chain steps at most once a period)");
  checkGoalDriving(check);
  // A robot that cannot cross one bin in a period lags the chain (it keeps its goal until it arrives).
  const auto [bx, by] = resolveBinCounts(p.bins_x, p.bins_y, check.model.grid);
  const double crossing_s =
      std::max(check.model.arena.width_m / bx, check.model.arena.height_m / by) / check.model.max_speed_m_per_s;
  if (crossing_s > p.period_s)
    check.warnings.push_back("markov-period = " + formatDouble(p.period_s) + " s is shorter than the " +
                             formatDouble(crossing_s) + " s a robot needs at max-speed to cross one bin; "
                             "robots still on their way keep their goal (summary: en_route_fraction_final)");
}

void registerMarkovSection(PartRegistry& registry) {
  SectionRegistration section;
  section.heading = "markov chain (controllers markov, psg-imc)";
  section.params<MarkovParams>()
      .add(binCountsParameter<MarkovParams>("markov-bins", "the chain's bins (its states)", &MarkovParams::bins_x,
                                            &MarkovParams::bins_y))
      .number("markov-period", "s", "time between chain steps (at least dt)", &MarkovParams::period_s, Range::positive())
      .number("markov-laziness", "", "probability of staying added to every row (1/2 makes every eigenvalue >= 0)",
              &MarkovParams::laziness, Range{0, 1, false, true, false})
      .option("markov-adjacency", "moves between bins sharing a side (four) or also a corner (eight)",
              &MarkovParams::adjacency, "adjacency",
              {{"four", control::BinAdjacency::Four}, {"eight", control::BinAdjacency::Eight}});
  registry.add(std::move(section));
}

std::unique_ptr<Controller> buildGuidance(const PartBuildContext& context, std::optional<double> psg_gain) {
  return std::make_unique<MarkovGuidance>(context.model, context.params<MarkovParams>(),
                                          context.params<GoalDrivingParams>().approach_time_s, psg_gain,
                                          context.streamSeed(kMarkovStream));
}

}  // namespace

void registerMarkovControllers(PartRegistry& registry) {
  registerMarkovSection(registry);

  ControllerRegistration markov;
  markov.name = "markov";
  markov.description =
      "homogeneous Markov-chain guidance on bins (Açıkmeşe & Bayard 2012): a robot knows only its bin";
  markov.traits.knowledge = RobotKnowledge::OwnPosition;
  markov.reads<MarkovParams>().reads<GoalDrivingParams>();
  markov.validate = checkMarkov;
  markov.build = [](const PartBuildContext& context) { return buildGuidance(context, std::nullopt); };
  registry.add(std::move(markov));

  ControllerRegistration psg;
  psg.name = "psg-imc";
  psg.description =
      "inhomogeneous Markov chains with Hellinger feedback (Bandyopadhyay, Chung & Hadaegh 2017): the swarm's "
      "histogram, or each robot's own estimate with a distributed estimator";
  psg.traits.knowledge = RobotKnowledge::AllPositions;
  psg.traits.either_estimate = true;
  psg.reads<MarkovParams>().reads<GoalDrivingParams>();
  psg.params<PsgImcParams>().number("psg-gain", "",
                                    "g = min(1, psg-gain x Hellinger(histogram, p*)): the share of the chain's moves "
                                    "kept (1: the Hellinger distance itself as the paper's tuning parameter)",
                                    &PsgImcParams::gain, Range::positive());
  psg.validate = checkMarkov;
  psg.build = [](const PartBuildContext& context) { return buildGuidance(context, context.params<PsgImcParams>().gain); };
  registry.add(std::move(psg));
}

}  // namespace swarm::scenario

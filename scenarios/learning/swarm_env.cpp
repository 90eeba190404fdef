#include <swarm/learning/swarm_env.hpp>

#include <swarm/common/rng.hpp>
#include <swarm/scenario/factory.hpp>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>

namespace swarm::learning {
namespace sc = swarm::scenario;

void ActionController::compute(const sc::ControlInput& /*input*/, sc::ControlOutput& output, sc::StageTimer& /*timer*/) {
  output.velocity_targets_m_per_s = actions_;  // same size: a copy, no allocation
  // The field stays zero (setController zeroed it): a policy has none.
}

std::uint64_t derivedSeed(std::uint64_t batch_seed, std::uint64_t simulation, std::uint64_t episode) {
  return Rng::streamSeed(Rng::streamSeed(batch_seed, simulation), episode) >> 1;  // a valid `seed` (< 2^63)
}

SwarmEnv::SwarmEnv(const sc::ScenarioConfig& config) : config_(config) {
  params_ = envParams(config_);
  sc::ModelParams& parts = config_.params<sc::ModelParams>();
  if (config_.set_by_user.count("controller") != 0 && parts.controller != "none")
    throw InputError("controller = '" + parts.controller +
                     "': in a learning environment the actions are the law; leave controller unset");
  parts.controller = "none";  // replaced by the ActionController at every reset
  std::vector<std::string> warnings;
  const std::unique_ptr<sc::SimulationModel> model = sc::buildModel(config_, warnings);
  validateEnvParams(params_, *model, model->parts.estimator);

  agents_ = model->robots;
  agents_b_ = model->robots_b;
  mixed_ = agents_b_ > 0;
  robot_of_agent_.reserve(static_cast<std::size_t>(agents_));
  for (int type_b = 0; type_b < 2; ++type_b)
    for (int i = 0; i < agents_; ++i)
      if (model->isTypeB(i) == (type_b == 1)) robot_of_agent_.push_back(i);
  action_bound_m_per_s_ = model->max_speed_m_per_s;
  grid_ = model->grid;
  area_m2_ = grid_.width_m * grid_.height_m;

  ObservationLayout& l = layout_;
  l.own = 0;
  l.patch_cells = params_.patch_cells * params_.patch_cells;
  l.patch_hat = ObservationLayout::kOwnSize;
  l.patch_star = l.patch_hat + l.patch_cells;
  l.neighbours = l.patch_star + l.patch_cells;
  l.neighbour_slots = params_.neighbours;
  l.neighbour_features = mixed_ ? 6 : 5;
  l.size = l.neighbours + l.neighbour_slots * l.neighbour_features;

  own_observations_.assign(static_cast<std::size_t>(agents_) * l.size, 0.0f);
  own_rewards_.assign(static_cast<std::size_t>(agents_), 0.0);
  own_reward_terms_.assign(static_cast<std::size_t>(agents_) * kRewardTerms, 0.0);
  out_ = Outputs{own_observations_.data(), own_rewards_.data(), own_reward_terms_.data()};
  actions_ = PointArray::Zero(agents_, 2);

  if (params_.metric == RewardMetric::Hellinger) {
    bins_.emplace(grid_, params_.bins_x, params_.bins_y, model->obstacle_mask);
    histogram_ = Eigen::VectorXd::Zero(bins_->binCount());
    bin_masses_ = Eigen::VectorXd::Zero(bins_->binCount());
    masses_of_ = grid_.zeros();
  }
  if (params_.metric == RewardMetric::SlicedW2) {
    sliced_ = std::make_unique<control::SlicedWasserstein>(grid_, agents_);
    sliced_target_ = grid_.zeros();
  }
  const double largest_radius_m = model->radius_m.size() > 0 ? model->radius_m.maxCoeff() : 0.0;
  query_radius_m_ = std::max(params_.neighbours > 0 ? params_.radius_m : 0.0, 2.0 * largest_radius_m);
  cells_.emplace(grid_.width_m, grid_.height_m, query_radius_m_, agents_);
  contacts_.assign(static_cast<std::size_t>(agents_), 0);
  local_.assign(static_cast<std::size_t>(agents_), 0.0);
  near_key_.assign(static_cast<std::size_t>(agents_) * params_.neighbours, 0);
}

SwarmEnv::~SwarmEnv() = default;

void SwarmEnv::bind(const Outputs& outputs) { out_ = outputs; }

const sc::Simulation& SwarmEnv::simulation() const {
  if (!simulation_) throw ResetNeeded("the environment has no simulation yet: call reset() first");
  return *simulation_;
}

std::string SwarmEnv::agentName(int agent) const {
  const int a = agents_ - agents_b_;
  return agent < a ? "a_" + std::to_string(agent) : "b_" + std::to_string(agent - a);
}

void SwarmEnv::reset(std::uint64_t seed) {
  config_.params<sc::TimeParams>().seed = seed;
  simulation_.reset();
  actions_.setZero();
  broken_ = true;  // until the new episode is fully built
  simulation_ = std::make_unique<sc::Simulation>(config_);
  simulation_->setController(std::make_unique<ActionController>(actions_), ActionController::traits(),
                             "learning actions");
  seed_ = seed;
  steps_ = 0;
  below_ = 0;
  terminated_ = truncated_ = false;
  if (sliced_) sliced_target_.setZero();  // both set anew from the first p_star
  if (bins_) masses_of_.setZero();
  std::fill(out_.reward_terms, out_.reward_terms + static_cast<std::size_t>(agents_) * kRewardTerms, 0.0);
  observe();
  metric_0_ = metric_;
  broken_ = false;
}

template <class Real>
void SwarmEnv::checkActions(const Real* actions) const {
  for (int p = 0; p < 2 * agents_; ++p)
    if (!std::isfinite(static_cast<double>(actions[p]))) {
      const double v = static_cast<double>(actions[p]);
      throw InputError("step: the action of agent '" + agentName(p / 2) + "' (row " + std::to_string(p / 2) +
                       ", component " + std::to_string(p % 2) + ") is " + (std::isnan(v) ? "NaN" : v > 0 ? "inf" : "-inf") +
                       "; actions are finite velocity targets (m/s)");
    }
}

template <class Real>
void SwarmEnv::step(const Real* actions) {
  if (!simulation_) throw ResetNeeded("step() before reset(): call reset() first");
  if (broken_) throw ResetNeeded("step() after a failed step or reset: call reset() first");
  if (terminated_ || truncated_)
    throw ResetNeeded(std::string("step() after the episode ended (") + (terminated_ ? "terminated" : "truncated") +
                      " at period " + std::to_string(steps_) + "): call reset() first");
  checkActions(actions);
  for (int p = 0; p < agents_; ++p) {
    const int i = robot_of_agent_[static_cast<std::size_t>(p)];
    actions_(i, 0) = static_cast<double>(actions[2 * p]);
    actions_(i, 1) = static_cast<double>(actions[2 * p + 1]);
  }
  broken_ = true;  // until the period is done: a fault leaves the simulation mid-period
  simulation_->recomputeTargets();
  // The effort of what the plant follows this period (after the speed limit).
  const PointArray& u = simulation_->state().velocity_targets_m_per_s;
  const double inv_bound2 = 1.0 / (action_bound_m_per_s_ * action_bound_m_per_s_);
  for (int p = 0; p < agents_; ++p) {
    const int i = robot_of_agent_[static_cast<std::size_t>(p)];
    out_.reward_terms[static_cast<std::size_t>(p) * kRewardTerms + kEffort] = u.row(i).squaredNorm() * inv_bound2;
  }
  simulation_->advance();
  ++steps_;
  const double previous = metric_;
  observe();
  broken_ = false;

  const double shared = metric_0_ > 0.0 ? -(metric_ - previous) / metric_0_ : -(metric_ - previous);
  for (int p = 0; p < agents_; ++p) {
    const int i = robot_of_agent_[static_cast<std::size_t>(p)];
    double* terms = out_.reward_terms + static_cast<std::size_t>(p) * kRewardTerms;
    terms[kShared] = shared;
    terms[kLocal] = local_[static_cast<std::size_t>(i)];
    terms[kContacts] = contacts_[static_cast<std::size_t>(i)];
    out_.rewards[p] = params_.shared_weight * terms[kShared] + params_.local_weight * terms[kLocal] -
                      params_.contact_weight * terms[kContacts] - params_.effort_weight * terms[kEffort];
  }
  if (params_.done_threshold > 0.0) {
    below_ = metric_ < params_.done_threshold ? below_ + 1 : 0;
    terminated_ = below_ >= params_.done_periods;
  }
  truncated_ = steps_ >= params_.episode_periods;
}

double SwarmEnv::computeMetric() {
  const sc::SimulationState& s = simulation_->state();
  switch (params_.metric) {
    case RewardMetric::None: return 0.0;
    case RewardMetric::L2: return s.l2_error;
    case RewardMetric::Hellinger: {
      if (s.p_star != masses_of_) {  // a relay or a moving target: rarely, and compared in O(cells)
        control::binMasses(*bins_, s.p_star, bin_masses_);
        masses_of_ = s.p_star;
      }
      const Eigen::Index counted = control::binHistogram(*bins_, s.positions_m, histogram_, s.all_counted ? nullptr : &s.counted);
      return counted > 0 ? control::hellingerDistance(histogram_, bin_masses_) : 1.0;
    }
    case RewardMetric::SlicedW2:
      if (s.p_star != sliced_target_) {  // a relay or a moving target: rarely, and compared in O(cells)
        sliced_->setTarget(s.p_star);
        sliced_target_ = s.p_star;
      }
      return sliced_->distance(s.positions_m);
  }
  return 0.0;
}

void SwarmEnv::observe() {
  const sc::SimulationState& s = simulation_->state();
  const sc::SimulationModel& model = simulation_->model();
  const ObservationLayout& l = layout_;
  const int k = params_.patch_cells, half = k / 2;
  const double inv_w = 1.0 / grid_.width_m, inv_h = 1.0 / grid_.height_m;
  const double inv_v = 1.0 / action_bound_m_per_s_, inv_r = 1.0 / params_.radius_m;
  const double dx = grid_.dx(), dy = grid_.dy(), inv_dx = 1.0 / dx, inv_dy = 1.0 / dy;
  const bool headings = s.headings_rad.size() > 0;
  const bool own_patch = params_.patch_source == PatchSource::Own && k > 0;
  if (own_patch && s.local_estimates.empty())
    throw ContractError("learning: obs-patch-source own without the robots' own estimates");
  const double r_neighbour2 = params_.radius_m * params_.radius_m;
  const int slots = layout_.neighbour_slots;

  // Neighbours and contacts from one pass over the close pairs (each pair once, both robots
  // updated): each robot keeps its m nearest sorted by (distance, index) as they come, so the result
  // does not depend on the order of the pairs.
  cells_->build(s.positions_m);
  std::fill(contacts_.begin(), contacts_.end(), 0);
  // A neighbour's key orders by distance, then index: the float squared distance (non-negative, so
  // its bits order as integers) above the index. Each robot's m slots start empty (the largest key)
  // and a key is merged in with min / max over all m slots: no data-dependent branch.
  constexpr std::uint64_t kEmpty = ~std::uint64_t{0};
  std::fill(near_key_.begin(), near_key_.end(), kEmpty);
  const auto keep = [&](int i, int j, double d2) {
    std::uint64_t* keys = near_key_.data() + static_cast<std::size_t>(i) * slots;
    const std::uint64_t key = static_cast<std::uint64_t>(std::bit_cast<std::uint32_t>(static_cast<float>(d2))) << 32 |
                              static_cast<std::uint32_t>(j);
    for (int q = slots - 1; q > 0; --q) keys[q] = std::max(keys[q - 1], std::min(keys[q], key));
    keys[0] = std::min(keys[0], key);
  };
  cells_->forEachPairWithin(query_radius_m_, 0, cells_->cellCount(), [&](int i, int j, double, double, double d2) {
    const double reach = model.radius_m(i) + model.radius_m(j);
    const int touching = d2 < reach * reach ? 1 : 0;
    contacts_[static_cast<std::size_t>(i)] += touching;
    contacts_[static_cast<std::size_t>(j)] += touching;
    if (slots > 0 && d2 < r_neighbour2) {
      keep(i, j, d2);
      keep(j, i, d2);
    }
  });

  // Bilinear weights along each axis for the patch's k samples, clamped as the field sampler clamps.
  int ix0[kMaxPatchCells], iy0[kMaxPatchCells];
  double tx[kMaxPatchCells], ty[kMaxPatchCells];
  for (int p = 0; p < agents_; ++p) {
    const int i = robot_of_agent_[static_cast<std::size_t>(p)];
    float* o = out_.observations + static_cast<std::size_t>(p) * l.size;
    const double x = s.positions_m(i, 0), y = s.positions_m(i, 1);
    o[0] = static_cast<float>(x * inv_w);
    o[1] = static_cast<float>(y * inv_h);
    o[2] = static_cast<float>(s.velocities_m_per_s(i, 0) * inv_v);
    o[3] = static_cast<float>(s.velocities_m_per_s(i, 1) * inv_v);
    o[4] = headings ? static_cast<float>(std::cos(s.headings_rad(i))) : 0.0f;
    o[5] = headings ? static_cast<float>(std::sin(s.headings_rad(i))) : 0.0f;

    double mismatch = 0.0;  // (p_star - p_hat) * W H at the robot: the local reward
    if (k > 0) {
      float* hat = o + l.patch_hat;
      float* star = o + l.patch_star;
      // Samples one cell apart: each grid row's interpolation along x serves two rows of samples
      // (away from the clamped edges).
      for (int a = 0; a < k; ++a) {
        control::locateCell(x + (a - half) * dx, inv_dx, grid_.nx, ix0[a], tx[a]);
        control::locateCell(y + (a - half) * dy, inv_dy, grid_.ny, iy0[a], ty[a]);
      }
      double rows[2][2][kMaxPatchCells];  // [lower / upper row][p_star / p_hat][sample along x]
      int row_of[2] = {-1, -1};
      const GridField* fields[2] = {&s.p_star, own_patch ? nullptr : &s.p_hat};
      const auto alongX = [&](int row, double (&out)[2][kMaxPatchCells]) {
        for (int f = 0; f < 2; ++f) {
          if (fields[f] == nullptr) continue;
          const double* r = fields[f]->data() + static_cast<std::ptrdiff_t>(row) * grid_.nx;
          for (int a = 0; a < k; ++a) out[f][a] = r[ix0[a]] + tx[a] * (r[ix0[a] + 1] - r[ix0[a]]);
        }
      };
      for (int b = 0; b < k; ++b) {
        const int lo = iy0[b];
        if (row_of[1] == lo) {  // the previous upper row is this lower one
          for (int f = 0; f < 2; ++f) std::copy_n(rows[1][f], k, rows[0][f]);
          row_of[0] = lo;
        } else if (row_of[0] != lo) {
          alongX(lo, rows[0]);
          row_of[0] = lo;
        }
        if (row_of[1] != lo + 1) {
          alongX(lo + 1, rows[1]);
          row_of[1] = lo + 1;
        }
        for (int f = 0; f < 2; ++f) {
          if (fields[f] == nullptr) continue;
          float* out = (f == 0 ? star : hat) + b * k;
          for (int a = 0; a < k; ++a)
            out[a] = static_cast<float>((rows[0][f][a] + ty[b] * (rows[1][f][a] - rows[0][f][a])) * area_m2_);
          if (b == half) {  // the centre sample is the robot's own position: the local mismatch
            const double centre = rows[0][f][half] + ty[b] * (rows[1][f][half] - rows[0][f][half]);
            mismatch += f == 0 ? centre : -centre;
          }
        }
      }
      if (own_patch) {
        mismatch -= control::sampleBilinear(grid_, s.p_hat, x, y);
        const double* c = s.local_estimates.coefficients.row(i).data();
        const double mass = c[control::CosineBasis::kConstantMode] * area_m2_;
        const double scale = mass > 0.0 ? area_m2_ / mass : 0.0;
        for (int b = 0; b < k; ++b)
          for (int a = 0; a < k; ++a) {
            double value = 0.0, gx = 0.0, gy = 0.0;
            const double px = std::clamp(x + (a - half) * dx, 0.0, grid_.width_m);
            const double py = std::clamp(y + (b - half) * dy, 0.0, grid_.height_m);
            s.local_estimates.basis->evaluate(c, px, py, value, gx, gy);
            hat[b * k + a] = static_cast<float>(value * scale);
          }
      }
    } else {
      mismatch = control::sampleBilinear(grid_, s.p_star, x, y) - control::sampleBilinear(grid_, s.p_hat, x, y);
    }
    local_[static_cast<std::size_t>(i)] = mismatch * area_m2_;

    const std::uint64_t* keys = near_key_.data() + static_cast<std::size_t>(i) * slots;
    float* slot = o + l.neighbours;
    for (int q = 0; q < slots; ++q, slot += l.neighbour_features) {
      if (keys[q] == kEmpty) {
        std::fill(slot, slot + l.neighbour_features, 0.0f);
        continue;
      }
      const int j = static_cast<int>(keys[q] & 0xffffffffu);
      slot[0] = static_cast<float>((s.positions_m(j, 0) - x) * inv_r);
      slot[1] = static_cast<float>((s.positions_m(j, 1) - y) * inv_r);
      slot[2] = static_cast<float>(s.velocities_m_per_s(j, 0) * inv_v);
      slot[3] = static_cast<float>(s.velocities_m_per_s(j, 1) * inv_v);
      slot[4] = 1.0f;
      if (mixed_) slot[5] = model.isTypeB(j) ? 1.0f : 0.0f;
    }
  }
  metric_ = computeMetric();
}

template void SwarmEnv::step<float>(const float*);
template void SwarmEnv::step<double>(const double*);
template void SwarmEnv::checkActions<float>(const float*) const;
template void SwarmEnv::checkActions<double>(const double*) const;

}  // namespace swarm::learning

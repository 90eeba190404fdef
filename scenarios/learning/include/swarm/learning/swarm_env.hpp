// A multi-agent learning environment over one simulation (docs/learning.md): every robot is an agent
// whose action is its velocity target (m/s) and whose observation is a fixed-length float32 vector.
// The actions reach the plant through a controller (ActionController) like any law's targets, so the
// speed limit, every plant (ideal, box2d, diff-drive, double-integrator), the guards and the outputs
// apply unchanged. One step is one control period:
//
//   actions -> velocity targets (speed limit) -> plant -> estimator -> observations, rewards, done
//
// Agents are ordered by group: the robots of type a (radius) in index order, then those of type b
// (radius-b, mixed swarms), so that each group's rows are contiguous.
#pragma once

#include <swarm/common/cell_list.hpp>
#include <swarm/control/bins.hpp>
#include <swarm/control/sliced_wasserstein.hpp>
#include <swarm/learning/env_params.hpp>
#include <swarm/scenario/simulation.hpp>

#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace swarm::learning {

// A step before the first reset or after the episode ended (terminated or truncated).
class ResetNeeded : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The controller the environment installs: the targets are the actions written into its buffer
// (N x 2, robot order) between periods; no field. Its agents observe the estimate, the robots' own
// where the estimator makes them and the central one otherwise, so it pairs with every estimator.
class ActionController final : public scenario::Controller {
 public:
  explicit ActionController(const PointArray& actions_m_per_s) : actions_(actions_m_per_s) {}
  void compute(const scenario::ControlInput& input, scenario::ControlOutput& output, scenario::StageTimer& timer) override;
  static scenario::ControllerTraits traits() {
    return scenario::ControllerTraits{scenario::RobotKnowledge::CentralEstimate, /*either_estimate=*/true};
  }

 private:
  const PointArray& actions_;
};

// Where each part of an agent's observation starts (floats) and how long it is.
struct ObservationLayout {
  int own = 0;               // x / W, y / H, vx / v_max, vy / v_max, cos heading, sin heading (0, 0 without headings)
  static constexpr int kOwnSize = 6;
  int patch_hat = 0;         // k x k of p_hat * W H (row-major, row 0 = smallest y, the robot at the centre)
  int patch_star = 0;        // the same of p_star
  int patch_cells = 0;       // k * k
  int neighbours = 0;        // m slots of neighbour_features: dx / r, dy / r, vx / v_max, vy / v_max, present (1 / 0)
  int neighbour_slots = 0;   // [, type b (1 / 0) in mixed swarms], nearest first
  int neighbour_features = 0;
  int size = 0;
};

// Reward terms per agent, unweighted, in this order (the reward is their weighted sum, penalties negated).
enum RewardTerm { kShared = 0, kLocal = 1, kContacts = 2, kEffort = 3, kRewardTerms = 4 };

class SwarmEnv {
 public:
  // Validates the configuration and the environment's options (InputError); builds nothing yet: the
  // first reset builds the simulation.
  explicit SwarmEnv(const scenario::ScenarioConfig& config);
  ~SwarmEnv();
  SwarmEnv(const SwarmEnv&) = delete;
  SwarmEnv& operator=(const SwarmEnv&) = delete;

  // The outputs: the environment's own arrays, or slices of a batch's stacked ones (VectorEnv).
  struct Outputs {
    float* observations = nullptr;   // N x layout().size
    double* rewards = nullptr;       // N
    double* reward_terms = nullptr;  // N x kRewardTerms
  };
  void bind(const Outputs& outputs);
  const Outputs& outputs() const { return out_; }

  // A new episode from this simulation seed (the configuration's `seed`): builds the simulation,
  // places the robots, writes the observations. Rewards keep the last step's values.
  void reset(std::uint64_t seed);
  // One control period with these actions (N x 2 velocity targets in m/s, agent order). Throws
  // InputError naming the agent for a non-finite action (before anything moves), ResetNeeded after
  // the episode ended, NumericalFault from the simulation (then a reset is needed).
  template <class Real>
  void step(const Real* actions_m_per_s);

  // Checks actions without stepping (the batch checks every simulation's before stepping any).
  template <class Real>
  void checkActions(const Real* actions_m_per_s) const;

  bool started() const { return simulation_ != nullptr; }
  bool terminated() const { return terminated_; }
  bool truncated() const { return truncated_; }
  bool done() const { return terminated_ || truncated_ || broken_; }
  std::int64_t episodeSteps() const { return steps_; }
  std::uint64_t seed() const { return seed_; }
  double metric() const { return metric_; }          // the reward metric now (0 for none)
  double initialMetric() const { return metric_0_; }  // at the episode's start

  int agents() const { return agents_; }
  int agentsOfTypeB() const { return agents_b_; }
  int robotOfAgent(int agent) const { return robot_of_agent_[static_cast<std::size_t>(agent)]; }
  const ObservationLayout& layout() const { return layout_; }
  double actionBound_m_per_s() const { return action_bound_m_per_s_; }
  const EnvParams& params() const { return params_; }
  const scenario::ScenarioConfig& config() const { return config_; }
  // Valid after the first reset.
  const scenario::Simulation& simulation() const;
  // The agent's name: a_<k> for the k-th robot of type a, b_<k> for type b.
  std::string agentName(int agent) const;

 private:
  void observe();          // observations, metric, contacts of the current state
  double computeMetric();  // the reward metric of the current state

  scenario::ScenarioConfig config_;
  EnvParams params_;
  int agents_ = 0, agents_b_ = 0;
  bool mixed_ = false;
  std::vector<int> robot_of_agent_;
  ObservationLayout layout_;
  double action_bound_m_per_s_ = 0.0;
  control::Grid grid_;
  double area_m2_ = 1.0;

  std::unique_ptr<scenario::Simulation> simulation_;
  PointArray actions_;  // robot order, read by the ActionController
  std::vector<float> own_observations_;
  std::vector<double> own_rewards_, own_reward_terms_;
  Outputs out_;

  std::optional<control::BinGrid> bins_;
  Eigen::VectorXd histogram_, bin_masses_;
  GridField masses_of_;  // the target bin_masses_ are of
  std::unique_ptr<control::SlicedWasserstein> sliced_;
  GridField sliced_target_;  // the target the sliced distance holds
  std::optional<CellList> cells_;
  double query_radius_m_ = 0.0;
  // Per robot: touching robots, the local mismatch, and the m nearest neighbours (sort keys).
  std::vector<int> contacts_;
  std::vector<double> local_;
  std::vector<std::uint64_t> near_key_;

  std::uint64_t seed_ = 0;
  std::int64_t steps_ = 0;
  double metric_ = 0.0, metric_0_ = 0.0;
  int below_ = 0;  // consecutive periods with the metric below done-threshold
  bool terminated_ = false, truncated_ = false, broken_ = false;
};

// The seed of episode `episode` of simulation `simulation` in a batch seeded `batch_seed`:
// Rng::streamSeed(Rng::streamSeed(batch_seed, simulation), episode) >> 1 (common/rng.hpp; the top bit
// dropped, so that it is a valid `seed` parameter, 0 to 2^63 - 1). A function of the three numbers
// only: the same for any batch size and thread count.
std::uint64_t derivedSeed(std::uint64_t batch_seed, std::uint64_t simulation, std::uint64_t episode);

}  // namespace swarm::learning

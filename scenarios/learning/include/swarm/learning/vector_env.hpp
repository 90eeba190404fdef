// M independent learning environments stepped together on the thread pool (docs/learning.md): one
// chunk per simulation, so each runs on one thread and its result does not depend on which. The
// outputs are stacked arrays allocated once (M x N x ...): views of them stay valid for the batch's
// life. A simulation whose episode ends resets itself at once with its next derived seed; its last
// observation is kept in finalObservations() and the step's rewards and flags are those of the end.
#pragma once

#include <swarm/learning/swarm_env.hpp>

#include <cstdint>
#include <memory>
#include <vector>

namespace swarm::learning {

class VectorEnv {
 public:
  // Throws InputError for simulations < 1 or a configuration any environment refuses.
  VectorEnv(int simulations, const scenario::ScenarioConfig& config);

  // Every simulation j starts episode 0 with derivedSeed(batch_seed, j, 0).
  void reset(std::uint64_t batch_seed);
  // actions: M x N x 2 (agent order), m/s. Every simulation's actions are checked first (InputError
  // naming the simulation and the agent), so a bad batch moves nothing. A fault inside one (NumericalFault,
  // the lowest-numbered simulation's) leaves the batch needing reset() (ResetNeeded until then).
  template <class Real>
  void step(const Real* actions_m_per_s);

  int simulations() const { return static_cast<int>(envs_.size()); }
  int agents() const { return envs_.front()->agents(); }
  const SwarmEnv& env(int j) const { return *envs_[static_cast<std::size_t>(j)]; }
  const ObservationLayout& layout() const { return envs_.front()->layout(); }
  std::uint64_t batchSeed() const { return batch_seed_; }
  bool started() const { return started_; }

  // M x N x layout().size; M x N x layout().size (the episodes that ended in the last step; other
  // rows keep older values); M x N; M x N x kRewardTerms; M each.
  float* observations() { return observations_.data(); }
  float* finalObservations() { return final_observations_.data(); }
  double* rewards() { return rewards_.data(); }
  double* rewardTerms() { return reward_terms_.data(); }
  unsigned char* terminated() { return terminated_.data(); }
  unsigned char* truncated() { return truncated_.data(); }
  double* metrics() { return metrics_.data(); }                // the metric after the step (before any reset)
  std::int64_t* episodes() { return episodes_.data(); }        // the episode each simulation is in now
  std::int64_t* episodeSteps() { return episode_steps_.data(); }  // periods into it
  std::uint64_t* seeds() { return seeds_.data(); }             // its seed

 private:
  void collect(int j);  // the flags and counters of simulation j into the stacked arrays

  std::vector<std::unique_ptr<SwarmEnv>> envs_;
  std::vector<float> observations_, final_observations_;
  std::vector<double> rewards_, reward_terms_, metrics_;
  std::vector<unsigned char> terminated_, truncated_;
  std::vector<std::int64_t> episodes_, episode_steps_;
  std::vector<std::uint64_t> seeds_;
  std::uint64_t batch_seed_ = 0;
  bool started_ = false;
  bool broken_ = false;
};

}  // namespace swarm::learning

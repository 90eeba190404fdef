#include <swarm/learning/vector_env.hpp>

#include <swarm/common/parallel.hpp>

#include <algorithm>

namespace swarm::learning {

VectorEnv::VectorEnv(int simulations, const scenario::ScenarioConfig& config) {
  if (simulations < 1)
    throw InputError("VectorEnv: simulations = " + std::to_string(simulations) + ": allowed >= 1");
  envs_.reserve(static_cast<std::size_t>(simulations));
  envs_.push_back(std::make_unique<SwarmEnv>(config));  // validates once; the others are copies of it
  for (int j = 1; j < simulations; ++j) envs_.push_back(std::make_unique<SwarmEnv>(envs_.front()->config()));
  const std::size_t m = envs_.size(), n = static_cast<std::size_t>(agents());
  const std::size_t d = static_cast<std::size_t>(layout().size);
  observations_.assign(m * n * d, 0.0f);
  final_observations_.assign(m * n * d, 0.0f);
  rewards_.assign(m * n, 0.0);
  reward_terms_.assign(m * n * kRewardTerms, 0.0);
  metrics_.assign(m, 0.0);
  terminated_.assign(m, 0);
  truncated_.assign(m, 0);
  episodes_.assign(m, 0);
  episode_steps_.assign(m, 0);
  seeds_.assign(m, 0);
  for (std::size_t j = 0; j < m; ++j)
    envs_[j]->bind(SwarmEnv::Outputs{observations_.data() + j * n * d, rewards_.data() + j * n,
                                     reward_terms_.data() + j * n * kRewardTerms});
}

void VectorEnv::collect(int j) {
  const SwarmEnv& e = *envs_[static_cast<std::size_t>(j)];
  terminated_[static_cast<std::size_t>(j)] = e.terminated() ? 1 : 0;
  truncated_[static_cast<std::size_t>(j)] = e.truncated() ? 1 : 0;
  metrics_[static_cast<std::size_t>(j)] = e.metric();
}

void VectorEnv::reset(std::uint64_t batch_seed) {
  broken_ = true;
  batch_seed_ = batch_seed;
  defaultThreadPool().run(simulations(), [&](int j) {
    const std::size_t s = static_cast<std::size_t>(j);
    seeds_[s] = derivedSeed(batch_seed, s, 0);
    episodes_[s] = 0;
    episode_steps_[s] = 0;
    envs_[s]->reset(seeds_[s]);
    collect(j);
  });
  std::fill(rewards_.begin(), rewards_.end(), 0.0);
  broken_ = false;
  started_ = true;
}

template <class Real>
void VectorEnv::step(const Real* actions) {
  if (!started_) throw ResetNeeded("VectorEnv: step() before reset(): call reset() first");
  if (broken_) throw ResetNeeded("VectorEnv: step() after a failed step or reset: call reset() first");
  const std::size_t per_simulation = 2 * static_cast<std::size_t>(agents());
  for (int j = 0; j < simulations(); ++j) {
    try {
      envs_[static_cast<std::size_t>(j)]->checkActions(actions + j * per_simulation);
    } catch (const InputError& e) {
      throw InputError("VectorEnv: simulation " + std::to_string(j) + ": " + e.what());
    }
  }
  broken_ = true;
  const std::size_t row = static_cast<std::size_t>(agents()) * layout().size;
  defaultThreadPool().run(simulations(), [&](int j) {
    const std::size_t s = static_cast<std::size_t>(j);
    SwarmEnv& e = *envs_[s];
    e.step(actions + s * per_simulation);
    collect(j);
    episode_steps_[s] = e.episodeSteps();
    if (e.done()) {  // the next episode at once, with the next derived seed
      std::copy_n(observations_.data() + s * row, row, final_observations_.data() + s * row);
      ++episodes_[s];
      seeds_[s] = derivedSeed(batch_seed_, s, static_cast<std::uint64_t>(episodes_[s]));
      e.reset(seeds_[s]);
      episode_steps_[s] = 0;
    }
  });
  broken_ = false;
}

template void VectorEnv::step<float>(const float*);
template void VectorEnv::step<double>(const double*);

}  // namespace swarm::learning

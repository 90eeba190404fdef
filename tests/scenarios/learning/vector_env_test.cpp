// Batches: any thread count gives bitwise the same batch, simulation j of a batch is the single
// environment seeded with its derived seed (so it does not depend on M or its neighbours), episodes
// restart with the next derived seed, and a bad action anywhere moves nothing.
#include <swarm/learning/vector_env.hpp>
#include <swarm/scenario/run.hpp>

#include "../../common/input_error_text.hpp"
#include "../../common/thread_count_guard.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

namespace swarm::learning {
namespace {
namespace sc = swarm::scenario;

sc::ScenarioConfig config(const std::string& plant, int periods = 500) {
  sc::ScenarioConfig c = sc::scenarioDefaults(sc::builtinScenario("transport"));
  sc::setParameter(c, "robots", "96", "test");
  sc::setParameter(c, "plant", plant, "test");
  setEnvParameter(c, "episode-periods", std::to_string(periods), "test");
  return c;
}

// Actions that differ per simulation, agent and step (a fixed pattern, no RNG).
std::vector<double> actionsAt(int step, int simulations, int agents) {
  std::vector<double> a(static_cast<std::size_t>(simulations) * agents * 2);
  for (std::size_t k = 0; k < a.size(); ++k) a[k] = 0.1 * std::sin(0.7 * static_cast<double>(k) + 1.3 * step);
  return a;
}

std::vector<float> run(int threads, const std::string& plant, int steps) {
  test::ThreadCountGuard guard;
  guard.set(threads);
  VectorEnv batch(3, config(plant));
  batch.reset(42);
  for (int k = 0; k < steps; ++k) batch.step(actionsAt(k, 3, batch.agents()).data());
  const std::size_t size = 3 * static_cast<std::size_t>(batch.agents()) * batch.layout().size;
  return std::vector<float>(batch.observations(), batch.observations() + size);
}

TEST(VectorEnv, AnyThreadCountGivesBitwiseTheSameBatch) {
  for (const char* plant : {"ideal", "box2d"}) {
    const std::vector<float> one = run(1, plant, 6), two = run(2, plant, 6), five = run(5, plant, 6);
    EXPECT_EQ(std::memcmp(one.data(), two.data(), one.size() * sizeof(float)), 0) << plant;
    EXPECT_EQ(std::memcmp(one.data(), five.data(), one.size() * sizeof(float)), 0) << plant;
  }
}

TEST(VectorEnv, SimulationJIsTheSingleEnvironmentWithItsDerivedSeed) {
  VectorEnv batch(3, config("ideal"));
  batch.reset(42);
  SwarmEnv alone(config("ideal"));
  alone.reset(derivedSeed(42, 2, 0));
  const int n = batch.agents();
  const std::size_t row = static_cast<std::size_t>(n) * batch.layout().size;
  for (int k = 0; k < 5; ++k) {
    const std::vector<double> a = actionsAt(k, 3, n);
    batch.step(a.data());
    alone.step(a.data() + 2 * 2 * static_cast<std::size_t>(n));
  }
  EXPECT_EQ(std::memcmp(batch.observations() + 2 * row, alone.outputs().observations, row * sizeof(float)), 0);
  EXPECT_EQ(std::memcmp(batch.rewards() + 2 * n, alone.outputs().rewards, n * sizeof(double)), 0);
  EXPECT_EQ(batch.seeds()[2], derivedSeed(42, 2, 0));
}

TEST(VectorEnv, AnEndedEpisodeRestartsWithTheNextDerivedSeedAndKeepsItsLastObservation) {
  VectorEnv batch(2, config("ideal", 3));
  batch.reset(5);
  const int n = batch.agents();
  const std::size_t row = static_cast<std::size_t>(n) * batch.layout().size;
  SwarmEnv alone(config("ideal", 3));
  alone.reset(derivedSeed(5, 1, 0));
  for (int k = 0; k < 3; ++k) {
    const std::vector<double> a = actionsAt(k, 2, n);
    batch.step(a.data());
    alone.step(a.data() + 2 * static_cast<std::size_t>(n));
  }
  EXPECT_TRUE(batch.truncated()[0] && batch.truncated()[1]);
  EXPECT_EQ(batch.episodes()[1], 1);
  EXPECT_EQ(batch.episodeSteps()[1], 0);
  EXPECT_EQ(batch.seeds()[1], derivedSeed(5, 1, 1));
  EXPECT_EQ(std::memcmp(batch.finalObservations() + row, alone.outputs().observations, row * sizeof(float)), 0);
  alone.reset(derivedSeed(5, 1, 1));
  EXPECT_EQ(std::memcmp(batch.observations() + row, alone.outputs().observations, row * sizeof(float)), 0)
      << "the next episode's first observation";
  batch.step(actionsAt(3, 2, n).data());
  EXPECT_FALSE(batch.truncated()[1]);
}

TEST(VectorEnv, ABadActionAnywhereMovesNothingAndIsNamed) {
  VectorEnv batch(3, config("ideal"));
  EXPECT_THROW(batch.step(actionsAt(0, 3, batch.agents()).data()), ResetNeeded);
  batch.reset(1);
  std::vector<double> a = actionsAt(0, 3, batch.agents());
  a[2 * static_cast<std::size_t>(batch.agents()) * 2 + 5] = INFINITY;
  const std::string text = test::inputErrorText([&] { batch.step(a.data()); });
  EXPECT_NE(text.find("simulation 2: step: the action of agent 'a_2' (row 2, component 1) is inf"), std::string::npos)
      << text;
  for (int j = 0; j < 3; ++j) EXPECT_EQ(batch.env(j).episodeSteps(), 0) << j;
  EXPECT_NE(test::inputErrorText([&] { VectorEnv none(0, config("ideal")); }).find("simulations = 0"),
            std::string::npos);
}

}  // namespace
}  // namespace swarm::learning

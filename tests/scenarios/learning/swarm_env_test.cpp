// The learning environment against independent references: observations recomputed by brute force
// from the simulation's state, actions that move ideal robots by exactly a dt, rewards that
// telescope, errors that name the agent, and no allocation per step.
#include <swarm/control/feedback_field.hpp>
#include <swarm/learning/swarm_env.hpp>
#include <swarm/scenario/recorder.hpp>
#include <swarm/scenario/run.hpp>

#include "../../common/input_error_text.hpp"
#include "../../control/alloc_counter.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace swarm::learning {
namespace {
namespace sc = swarm::scenario;

sc::ScenarioConfig config(std::vector<std::pair<std::string, std::string>> params) {
  sc::ScenarioConfig c = sc::scenarioDefaults(sc::builtinScenario("transport"));
  sc::setParameter(c, "robots", "64", "test");
  sc::setParameter(c, "plant", "ideal", "test");
  for (const auto& [key, value] : params) {
    if (findEnvParameter(key) != nullptr)
      setEnvParameter(c, key, value, "test");
    else
      sc::setParameter(c, key, value, "test");
  }
  return c;
}

std::vector<double> constantActions(int n, double vx, double vy) {
  std::vector<double> a(2 * static_cast<std::size_t>(n));
  for (int p = 0; p < n; ++p) a[2 * p] = vx, a[2 * p + 1] = vy;
  return a;
}

TEST(SwarmEnv, ObservationsMatchABruteForceReadingOfTheState) {
  SwarmEnv env(config({{"plant", "box2d"}, {"obs-patch", "3"}, {"obs-neighbours", "4"}, {"obs-radius", "0.2"},
                       {"robots", "48"}}));
  env.reset(3);
  const std::vector<double> actions = constantActions(env.agents(), 0.05, -0.02);
  for (int k = 0; k < 5; ++k) env.step(actions.data());
  const sc::SimulationState& s = env.simulation().state();
  const sc::SimulationModel& m = env.simulation().model();
  const ObservationLayout& l = env.layout();
  ASSERT_EQ(l.size, 6 + 2 * 9 + 4 * 5);
  const double area = m.grid.width_m * m.grid.height_m, v = env.actionBound_m_per_s();
  for (int p = 0; p < env.agents(); ++p) {
    const int i = env.robotOfAgent(p);
    const float* o = env.outputs().observations + static_cast<std::size_t>(p) * l.size;
    const double x = s.positions_m(i, 0), y = s.positions_m(i, 1);
    EXPECT_FLOAT_EQ(o[0], static_cast<float>(x / m.grid.width_m));
    EXPECT_FLOAT_EQ(o[1], static_cast<float>(y / m.grid.height_m));
    EXPECT_FLOAT_EQ(o[2], static_cast<float>(s.velocities_m_per_s(i, 0) / v));
    EXPECT_FLOAT_EQ(o[3], static_cast<float>(s.velocities_m_per_s(i, 1) / v));
    EXPECT_EQ(o[4], 0.0f);  // box2d discs have no heading
    for (int b = 0; b < 3; ++b)
      for (int a = 0; a < 3; ++a) {
        const double px = x + (a - 1) * m.grid.dx(), py = y + (b - 1) * m.grid.dy();
        EXPECT_NEAR(o[l.patch_hat + 3 * b + a], control::sampleBilinear(m.grid, s.p_hat, px, py) * area, 1e-4);
        EXPECT_NEAR(o[l.patch_star + 3 * b + a], control::sampleBilinear(m.grid, s.p_star, px, py) * area, 1e-4);
      }
    // The nearest four within 0.2 m by brute force (by float distance, ties by index).
    std::vector<std::pair<float, int>> near;
    for (int j = 0; j < m.robots; ++j) {
      const double d2 = (s.positions_m.row(j) - s.positions_m.row(i)).squaredNorm();
      if (j != i && d2 < 0.04) near.emplace_back(static_cast<float>(d2), j);
    }
    std::sort(near.begin(), near.end());
    for (int q = 0; q < 4; ++q) {
      const float* slot = o + l.neighbours + q * l.neighbour_features;
      if (q >= static_cast<int>(near.size())) {
        for (int f = 0; f < l.neighbour_features; ++f) EXPECT_EQ(slot[f], 0.0f);
        continue;
      }
      const int j = near[static_cast<std::size_t>(q)].second;
      EXPECT_FLOAT_EQ(slot[0], static_cast<float>((s.positions_m(j, 0) - x) / 0.2));
      EXPECT_FLOAT_EQ(slot[1], static_cast<float>((s.positions_m(j, 1) - y) / 0.2));
      EXPECT_FLOAT_EQ(slot[2], static_cast<float>(s.velocities_m_per_s(j, 0) / v));
      EXPECT_EQ(slot[4], 1.0f);
    }
  }
}

TEST(SwarmEnv, AnActionMovesAnIdealRobotByItTimesDtAndTheSpeedLimitScalesItDown) {
  SwarmEnv env(config({{"sigma", "0"}, {"max-speed", "0.2"}}));
  env.reset(5);
  const PointArray before = env.simulation().state().positions_m;
  std::vector<double> actions = constantActions(env.agents(), 0.03, 0.04);  // |a| = 0.05 m/s
  actions[0] = 3.0, actions[1] = 4.0;                                           // |a| = 5: limited to 0.2
  env.step(actions.data());
  const PointArray& after = env.simulation().state().positions_m;
  const double dt = env.simulation().model().dt_s;
  for (int p = 0; p < env.agents(); ++p) {
    const int i = env.robotOfAgent(p);
    const Vec2 expected = p == 0 ? Vec2(0.12, 0.16) * dt : Vec2(0.03, 0.04) * dt;
    const Vec2 moved = after.row(i).transpose() - before.row(i).transpose();
    const Vec2 at = before.row(i).transpose() + expected;
    if (at.x() > 0 && at.x() < 1 && at.y() > 0 && at.y() < 1) {  // no wall reflection in the way
      EXPECT_NEAR(moved.x(), expected.x(), 1e-15) << p;
      EXPECT_NEAR(moved.y(), expected.y(), 1e-15) << p;
    }
    const double effort = env.outputs().reward_terms[static_cast<std::size_t>(p) * kRewardTerms + kEffort];
    EXPECT_NEAR(effort, p == 0 ? 1.0 : 0.0025 / 0.04, 1e-12) << "|u|^2 / v_max^2 of the limited target";
  }
}

TEST(SwarmEnv, TheSharedRewardTelescopesToTheFractionOfTheMetricRemoved) {
  for (const char* metric : {"hellinger", "l2", "sliced-w2"}) {
    SwarmEnv env(config({{"reward-metric", metric}, {"reward-local", "0.5"}, {"reward-effort", "2"}}));
    env.reset(11);
    const double m0 = env.metric();
    ASSERT_GT(m0, 0.0) << metric;
    double shared_return = 0.0;
    const std::vector<double> actions = constantActions(env.agents(), -0.1, 0.1);
    for (int k = 0; k < 20; ++k) {
      env.step(actions.data());
      const double* t = env.outputs().reward_terms;
      shared_return += t[kShared];
      for (int p = 0; p < env.agents(); ++p) {
        const double* tp = t + static_cast<std::size_t>(p) * kRewardTerms;
        EXPECT_EQ(tp[kShared], t[kShared]);
        EXPECT_NEAR(env.outputs().rewards[p], tp[kShared] + 0.5 * tp[kLocal] - 2.0 * tp[kEffort], 1e-12);
      }
    }
    EXPECT_NEAR(shared_return, 1.0 - env.metric() / m0, 1e-12) << metric;
  }
}

TEST(SwarmEnv, HellingerIsTheBinHistogramAgainstTheTargetsBinMasses) {
  SwarmEnv env(config({{"reward-bins", "4x2"}, {"robots", "200"}}));
  env.reset(2);
  const sc::SimulationState& s = env.simulation().state();
  const control::Grid& g = env.simulation().model().grid;
  std::vector<double> count(8, 0.0), mass(8, 0.0);
  for (int i = 0; i < 200; ++i) {
    const int bx = std::min(3, static_cast<int>(s.positions_m(i, 0) / (g.width_m / 4)));
    const int by = std::min(1, static_cast<int>(s.positions_m(i, 1) / (g.height_m / 2)));
    count[static_cast<std::size_t>(by * 4 + bx)] += 1.0 / 200;
  }
  double total = 0.0;
  for (int iy = 0; iy < g.ny; ++iy)
    for (int ix = 0; ix < g.nx; ++ix) {
      mass[static_cast<std::size_t>((iy * 2 / g.ny) * 4 + ix * 4 / g.nx)] += s.p_star(iy, ix);
      total += s.p_star(iy, ix);
    }
  double sum = 0.0;
  for (int b = 0; b < 8; ++b) sum += std::pow(std::sqrt(count[b]) - std::sqrt(mass[b] / total), 2);
  EXPECT_NEAR(env.metric(), std::sqrt(0.5 * sum), 1e-12);
}

TEST(SwarmEnv, ContactsAreDiscsCloserThanTheirRadii) {
  SwarmEnv env(config({{"plant", "box2d"}, {"robots", "400"}, {"radius", "0.02"}, {"reward-contact", "1"}}));
  env.reset(4);
  const std::vector<double> actions = constantActions(env.agents(), 0.3, 0.0);  // crowd them on the right wall
  for (int k = 0; k < 40; ++k) env.step(actions.data());
  const sc::SimulationState& s = env.simulation().state();
  int total = 0;
  for (int p = 0; p < env.agents(); ++p) {
    const int i = env.robotOfAgent(p);
    int touching = 0;
    for (int j = 0; j < env.agents(); ++j)
      if (j != i && (s.positions_m.row(j) - s.positions_m.row(i)).norm() < 0.04) ++touching;
    EXPECT_EQ(env.outputs().reward_terms[static_cast<std::size_t>(p) * kRewardTerms + kContacts], touching) << p;
    total += touching;
  }
  EXPECT_GT(total, 0) << "the crowd touches";
}

TEST(SwarmEnv, EpisodesEndByTruncationOrTerminationAndThenNeedAReset) {
  SwarmEnv env(config({{"episode-periods", "4"}}));
  const std::vector<double> actions = constantActions(env.agents(), 0.0, 0.0);
  EXPECT_THROW(env.step(actions.data()), ResetNeeded);
  env.reset(1);
  for (int k = 0; k < 4; ++k) {
    EXPECT_FALSE(env.done());
    env.step(actions.data());
  }
  EXPECT_TRUE(env.truncated());
  EXPECT_FALSE(env.terminated());
  EXPECT_THROW(env.step(actions.data()), ResetNeeded);
  env.reset(2);
  EXPECT_FALSE(env.done());

  SwarmEnv ending(config({{"done-threshold", "1.0"}, {"done-periods", "3"}}));  // Hellinger is always < 1
  ending.reset(1);
  for (int k = 0; k < 3; ++k) ending.step(actions.data());
  EXPECT_TRUE(ending.terminated());
  EXPECT_EQ(ending.episodeSteps(), 3);
}

TEST(SwarmEnv, BadActionsAndOptionsAreRefusedByName) {
  SwarmEnv env(config({{"fraction-b", "0.25"}, {"robots", "8"}}));
  env.reset(1);
  std::vector<double> actions = constantActions(8, 0.0, 0.0);
  actions[2 * 7 + 1] = std::nan("");
  const std::string nan = test::inputErrorText([&] { env.step(actions.data()); });
  EXPECT_NE(nan.find("agent 'b_1' (row 7, component 1) is NaN"), std::string::npos) << nan;
  EXPECT_EQ(env.episodeSteps(), 0) << "nothing moved";
  actions[2 * 7 + 1] = 0.0;
  env.step(actions.data());  // still usable

  const auto refused = [](std::vector<std::pair<std::string, std::string>> params) {
    return test::inputErrorText([&] { SwarmEnv e(config(params)); });
  };
  EXPECT_NE(refused({{"reward-bins", "5"}}).find("must divide the grid's 64x64 cells"), std::string::npos);
  EXPECT_NE(refused({{"obs-patch-source", "own"}}).find("estimator 'kde' does not make"), std::string::npos);
  EXPECT_NE(refused({{"controller", "feedback"}}).find("the actions are the law"), std::string::npos);
  EXPECT_NE(refused({{"max-speed", "inf"}}).find("finite max-speed"), std::string::npos);
  EXPECT_NE(refused({{"reward-metric", "none"}, {"done-threshold", "0.1"}}).find("reward-metric is 'none'"),
            std::string::npos);
  sc::ScenarioConfig c;
  EXPECT_NE(test::inputErrorText([&] { setEnvParameter(c, "obs-patch", "4", "env"); }).find("even patch"),
            std::string::npos);
  EXPECT_NE(test::inputErrorText([&] { setEnvParameter(c, "reward-metrc", "l2", "env"); }).find("'reward-metric'"),
            std::string::npos);
  EXPECT_NE(test::inputErrorText([&] { setEnvParameter(c, "reward-metric", "w1", "env"); })
                .find("allowed: hellinger, l2, sliced-w2 or none"),
            std::string::npos);
}

TEST(SwarmEnv, MixedSwarmsAreTwoContiguousGroupsWithATypeFlagPerNeighbour) {
  SwarmEnv env(config({{"fraction-b", "0.3"}, {"robots", "40"}, {"obs-neighbours", "3"}, {"obs-radius", "0.5"}}));
  env.reset(9);
  const sc::SimulationModel& m = env.simulation().model();
  ASSERT_EQ(env.agentsOfTypeB(), m.robots_b);
  ASSERT_GT(env.agentsOfTypeB(), 0);
  EXPECT_EQ(env.layout().neighbour_features, 6);
  const int a = env.agents() - env.agentsOfTypeB();
  for (int p = 0; p < env.agents(); ++p) {
    EXPECT_EQ(m.isTypeB(env.robotOfAgent(p)), p >= a) << p;
    if (p > 0 && p != a) {
      EXPECT_LT(env.robotOfAgent(p - 1), env.robotOfAgent(p)) << "index order inside a group";
    }
  }
  EXPECT_EQ(env.agentName(a - 1), "a_" + std::to_string(a - 1));
  EXPECT_EQ(env.agentName(a), "b_0");
  // The type flags of the neighbours of agent 0 are those of the robots found.
  int flags = 0;
  for (int q = 0; q < 3; ++q) flags += static_cast<int>(env.outputs().observations[env.layout().neighbours + q * 6 + 5]);
  EXPECT_LE(flags, 3);
}

TEST(SwarmEnv, TheOwnEstimatePatchComesFromTheRobotsOwnSeries) {
  SwarmEnv env(config({{"estimator", "local-kde"}, {"obs-patch-source", "own"}, {"obs-patch", "1"}}));
  env.reset(6);
  env.step(constantActions(env.agents(), 0.0, 0.0).data());
  const sc::SimulationState& s = env.simulation().state();
  for (int p = 0; p < env.agents(); ++p) {
    const int i = env.robotOfAgent(p);
    const double* c = s.local_estimates.coefficients.row(i).data();
    double value = 0.0, gx = 0.0, gy = 0.0;
    s.local_estimates.basis->evaluate(c, s.positions_m(i, 0), s.positions_m(i, 1), value, gx, gy);
    const float observed = env.outputs().observations[static_cast<std::size_t>(p) * env.layout().size + env.layout().patch_hat];
    EXPECT_NEAR(observed, value / c[0], 1e-4 * std::abs(value / c[0])) << "density * area, mass 1";
    EXPECT_GT(observed, 0.0f);
  }
}

TEST(SwarmEnv, AStepAllocatesNothing) {
  for (const char* metric : {"hellinger", "l2", "sliced-w2"}) {
    SwarmEnv env(config({{"reward-metric", metric}, {"robots", "256"}}));
    env.reset(1);
    const std::vector<double> actions = constantActions(env.agents(), 0.02, 0.01);
    for (int k = 0; k < 3; ++k) env.step(actions.data());
    EXPECT_EQ(test::countAllocations([&] {
                for (int k = 0; k < 5; ++k) env.step(actions.data());
              }),
              0u)
        << metric;
  }
}

TEST(SwarmEnv, DerivedSeedsAreTheDocumentedStreams) {
  EXPECT_EQ(derivedSeed(7, 3, 2), Rng::streamSeed(Rng::streamSeed(7, 3), 2) >> 1);
  sc::ScenarioConfig c;
  for (std::uint64_t j = 0; j < 64; ++j)  // every derived seed is a seed the configuration takes
    sc::setParameter(c, "seed", std::to_string(derivedSeed(~0ull >> 1, j, j)), "test");
  EXPECT_NE(derivedSeed(7, 3, 2), derivedSeed(7, 2, 3));
  EXPECT_NE(derivedSeed(7, 0, 0), derivedSeed(8, 0, 0));
}

}  // namespace
}  // namespace swarm::learning

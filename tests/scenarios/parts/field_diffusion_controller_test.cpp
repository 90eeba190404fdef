// controller field-diffusion (scenarios/parts/field_diffusion_controller.cpp) on robots, against its
// paper's claim (Li et al., IROS 2017): the swarm's stationary density is p*, so at steady state the
// error is the sampling error of N independent robots and falls like 1 / sqrt(N). Then bitwise runs
// for any thread count and the named refusals.
#include "part_test_support.hpp"

#include <swarm/common/hash.hpp>
#include "../sections.hpp"

#include <gtest/gtest.h>

#include "../../common/input_error_text.hpp"
#include "../../common/thread_count_guard.hpp"

#include <cmath>
#include <vector>

namespace swarm::scenario {
namespace {

// Ideal robots without a speed limit starting uniform, walking toward a cosine p* (amplitude 0.6).
// The walk holds each step for one period: a longer hold steps further between two readings of p*,
// and its stationary density drifts from p* (docs/baselines.md: H floor 0.045 at 0.1 s, 16,000 robots).
ScenarioConfig walkTowardCosine(int robots, double duration_s) {
  ScenarioConfig c;
  setParameters(c, {{"controller", "field-diffusion"},
                    {"plant", "ideal"},
                    {"robots", std::to_string(robots)},
                    {"max-speed", "inf"},
                    {"target", "cosine:1,1,0.6"},
                    {"fd-diffusion", "0.02"},
                    {"fd-walk-period", "0.02"},
                    {"duration", std::to_string(duration_s)},
                    {"quiet", "true"}});
  return c;
}

// Mean Hellinger distance on 8 x 8 bins from 8 s (the relaxation time 1 / (D pi^2) is 5 s) to 20 s.
double steadyStateHellinger(int robots) {
  Simulation simulation(walkTowardCosine(robots, 20.0));
  double sum = 0.0;
  int samples = 0;
  const std::int64_t periods = simulation.model().controlPeriods();
  for (std::int64_t k = 1; k <= periods; ++k) {
    simulation.advance();
    if (simulation.state().time_s >= 8.0 && k % 10 == 0) {
      sum += test::binHellinger(simulation, simulation.state().positions_m, 8);
      ++samples;
    }
  }
  return sum / samples;
}

TEST(FieldDiffusionController, SteadyStateErrorFallsLikeOneOverSqrtN) {
  const std::vector<int> sizes{250, 1000, 4000, 16000};
  std::vector<double> log_n, log_h;
  for (const int n : sizes) {
    const double h = steadyStateHellinger(n);
    RecordProperty("hellinger_" + std::to_string(n), std::to_string(h));
    log_n.push_back(std::log(n));
    log_h.push_back(std::log(h));
  }
  double mn = 0, mh = 0;
  for (std::size_t k = 0; k < sizes.size(); ++k) mn += log_n[k] / sizes.size(), mh += log_h[k] / sizes.size();
  double snh = 0, snn = 0;
  for (std::size_t k = 0; k < sizes.size(); ++k) {
    snh += (log_n[k] - mn) * (log_h[k] - mh);
    snn += (log_n[k] - mn) * (log_n[k] - mn);
  }
  const double slope = snh / snn;
  RecordProperty("slope", std::to_string(slope));
  EXPECT_NEAR(slope, -0.5, 0.1);
  // And the level is the sampling error's: E H^2 ~ (K - 1) / (8 N) for a multinomial histogram.
  EXPECT_LT(std::exp(log_h.back()), 1.3 * std::sqrt(63.0 / (8.0 * sizes.back())));
}

TEST(FieldDiffusionController, RunsAreBitwiseTheSameForAnyThreadCount) {
  std::vector<std::uint64_t> hashes;
  for (const int threads : {1, 2, 5}) {
    swarm::test::ThreadCountGuard guard;
    guard.set(threads);
    Simulation simulation(walkTowardCosine(9000, 1.0));
    for (int k = 0; k < 30; ++k) simulation.advance();
    hashes.push_back(hashArray(simulation.state().positions_m));
  }
  EXPECT_EQ(hashes[0], hashes[1]);
  EXPECT_EQ(hashes[0], hashes[2]);
}

TEST(FieldDiffusionController, RefusesBadParametersByName) {
  ScenarioConfig c = walkTowardCosine(100, 1.0);
  setParameters(c, {{"fd-walk-period", "0.001"}});
  const std::string error = swarm::test::inputErrorText([&] { Simulation simulation(c); });
  EXPECT_NE(error.find("fd-walk-period = 0.001"), std::string::npos) << error;
  EXPECT_NE(swarm::test::inputErrorText([&] { setParameter(c, "fd-diffusion", "-1", "test"); }).find("fd-diffusion"),
            std::string::npos);
}

}  // namespace
}  // namespace swarm::scenario

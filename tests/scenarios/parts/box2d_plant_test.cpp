// plant box2d with physics-regions: the parameter, the K = 1 path (today's plant, pinned), the
// partitioned path's determinism for any thread count, and what it writes to summary.json.
#include <swarm/common/hash.hpp>
#include <swarm/common/parallel.hpp>
#include <swarm/engine/partitioned_world.hpp>
#include "../sections.hpp"
#include <swarm/scenario/outputs.hpp>
#include <swarm/scenario/simulation.hpp>

#include <gtest/gtest.h>

#include <cstdint>
#include <string>

#include "../../common/thread_count_guard.hpp"

namespace swarm::scenario {
namespace {

std::string errorOf(const std::string& value) {
  ScenarioConfig c;
  try {
    setParameter(c, "physics-regions", value, "test");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

std::string formatted(const ScenarioConfig& c, const char* name) { return findParameter(name)->format(c); }

TEST(Box2dPlantRegions, ParameterTakesAutoOrAnInteger) {
  ScenarioConfig c;
  EXPECT_EQ(formatted(c, "physics-regions"), "\"auto\"");  // the default
  EXPECT_NE(formatConfigToml(c).find("physics-regions = \"auto\""), std::string::npos);
  setParameter(c, "physics-regions", "1", "test");
  EXPECT_EQ(formatted(c, "physics-regions"), "1");
  setParameter(c, "physics-regions", "auto", "test");
  EXPECT_EQ(formatted(c, "physics-regions"), "\"auto\"");
  setParameter(c, "physics-regions", " 3 ", "test");
  EXPECT_EQ(formatted(c, "physics-regions"), "3");
  EXPECT_NE(formatConfigToml(c).find("physics-regions = 3"), std::string::npos);
  for (const char* bad : {"0", "65", "two", "1.5", ""}) {
    const std::string message = errorOf(bad);
    EXPECT_NE(message.find("physics-regions"), std::string::npos) << bad << ": " << message;
    EXPECT_NE(message.find("auto or an integer in [1, 64]"), std::string::npos) << bad << ": " << message;
  }
  setParameter(c, "physics-ghosts", "kinematic", "test");
  EXPECT_EQ(formatted(c, "physics-ghosts"), "\"kinematic\"");
}

// auto picks strips by robot count, but strips take one Box2D step a substep: where the noise needs
// more (the large preset's old 10 ms substeps), auto runs one world and says why, instead of the
// error an explicit physics-regions = 2 gets.
TEST(Box2dPlantRegions, AutoFallsBackToOneWorldWhereTheNoiseNeedsMoreStepsThanStripsTake) {
  for (const int substeps : {2, 4}) {
    ScenarioConfig c;
    c.params<OutputParams>().quiet = true;
    setParameter(c, "robots", "5000", "test");  // two strips of 2,500
    setParameter(c, "arena-width", "2", "test");
    setParameter(c, "arena-height", "2", "test");
    setParameter(c, "substeps", std::to_string(substeps), "test");
    setParameter(c, "physics-regions", "auto", "test");
    const Simulation simulation(c);
    std::string warnings;
    for (const std::string& w : simulation.warnings()) warnings += w + "\n";
    const bool split = substeps == 2;  // 10 ms substeps: the paper's noise on 5 mm robots needs 2 steps
    EXPECT_EQ(warnings.find("physics-regions auto: 1 world, not 2 strips") != std::string::npos, split) << warnings;
    if (split) {
      setParameter(c, "physics-regions", "2", "test");
      EXPECT_THROW({ const Simulation explicit_two(c); }, InputError);
    }
  }
}

ScenarioConfig pinnedRun(const std::string& regions) {
  ScenarioConfig c;  // the run of Determinism.Box2dFinalPositionsArePinned
  c.params<SwarmParams>().robots = 256;
  c.params<TimeParams>().duration_s = 1.0;
  c.params<TimeParams>().seed = 7;
  c.params<OutputParams>().quiet = true;
  setParameter(c, "physics-regions", regions, "test");
  return c;
}

std::uint64_t finalHash(const ScenarioConfig& c) {
  Simulation simulation(c);
  while (simulation.state().steps < 50) simulation.advance();
  return hashArray(simulation.state().positions_m);
}

TEST(Box2dPlantRegions, OneRegionIsTodaysPlantBitForBit) {
  EXPECT_EQ(finalHash(pinnedRun("1")), 5180936604327624791ull);
}

TEST(Box2dPlantRegions, SameRunForOneAndTwoThreads) {
  const int saved = defaultThreadCount();
  setDefaultThreadCount(1);
  const std::uint64_t one = finalHash(pinnedRun("2"));
  setDefaultThreadCount(2);
  const std::uint64_t two = finalHash(pinnedRun("2"));
  setDefaultThreadCount(saved);
  EXPECT_EQ(one, two);
  EXPECT_NE(one, 5180936604327624791ull);  // another noise stream: the same physics, not the same run
}

TEST(Box2dPlantRegions, SummaryRecordsTheRegionsUsed) {
  ScenarioConfig c = pinnedRun("auto");
  c.params<SwarmParams>().robots = 5000;  // auto: one strip per 2,500 robots
  c.params<ArenaParams>().width_m = c.params<ArenaParams>().height_m = 2.0;
  Simulation simulation(c);
  simulation.advance();
  const std::vector<double> none;
  const RunHistory no_history{none, none};  // the plant's keys do not read it
  JsonObject summary;
  simulation.plant().writeSummary(summary, no_history);
  const auto scalars = readJsonScalars(summary.str());
  ASSERT_TRUE(scalars.has_value());
  EXPECT_EQ(jsonNumber(*scalars, "physics_regions").value_or(-1), 2) << summary.str();
  EXPECT_TRUE(jsonNumber(*scalars, "migrations").has_value()) << summary.str();
  EXPECT_GT(jsonNumber(*scalars, "mean_ghosts").value_or(0), 0.0) << summary.str();

  Simulation single(pinnedRun("1"));
  JsonObject one;
  single.plant().writeSummary(one, no_history);
  EXPECT_EQ(one.str().find("partition"), std::string::npos);
  EXPECT_NE(one.str().find("\"physics_regions\": 1"), std::string::npos) << one.str();
}

// The default run of 10,000 robots is four strips whatever the machine: the same command gives
// bitwise the same run for 1, 2 and 3 threads (more strips than threads, and fewer), and below 5,000
// robots the default is the one world of the pinned runs.
TEST(Box2dPlantRegions, DefaultStripsComeFromTheRobotCountAndRunTheSameOnAnyThreadCount) {
  test::ThreadCountGuard guard;
  ScenarioConfig c;
  c.params<OutputParams>().quiet = true;
  setParameter(c, "robots", "10000", "test");
  setParameter(c, "arena-width", "3.125", "test");  // the paper's area fraction (large10k)
  setParameter(c, "arena-height", "3.125", "test");
  setParameter(c, "grid", "88", "test");
  setParameter(c, "bandwidth", "0.096", "test");
  std::uint64_t reference = 0;
  for (const int threads : {1, 2, 3}) {
    guard.set(threads);
    Simulation simulation(c);
    for (int k = 0; k < 3; ++k) simulation.advance();
    const std::uint64_t hash = hashArray(simulation.state().positions_m) ^ (hashArray(simulation.state().velocities_m_per_s) << 1);
    JsonObject summary;
    const std::vector<double> none;
    simulation.plant().writeSummary(summary, RunHistory{none, none});
    EXPECT_NE(summary.str().find("\"physics_regions\": 4"), std::string::npos) << threads << " threads: " << summary.str();
    if (threads == 1)
      reference = hash;
    else
      EXPECT_EQ(hash, reference) << threads << " threads";
  }
  guard.set(2);
  EXPECT_EQ(finalHash(pinnedRun("auto")), 5180936604327624791ull);  // 256 robots: one world, the pin
}

TEST(Box2dPlantRegions, TooManyRegionsForTheArenaIsBadInput) {
  ScenarioConfig c = pinnedRun("40");  // 1 m arena: strips must be >= 4 cm
  try {
    Simulation simulation(c);
    FAIL() << "40 strips accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("physics-regions = 40: allowed 1 to"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace swarm::scenario

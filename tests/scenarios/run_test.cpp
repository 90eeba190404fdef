#include <swarm/scenario/builtin_parts.hpp>
#include <swarm/scenario/run.hpp>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>

namespace swarm::scenario {
namespace {

std::string readAll(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

class Run : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("swarm_run_test_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    std::filesystem::remove_all(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  ScenarioConfig config(const std::string& name) const {
    ScenarioConfig c;
    c.scenario = "transport";
    c.robots = 256;
    c.duration_s = 1.0;
    c.quiet = true;
    c.out_dir = (dir_ / name).string();
    return c;
  }
  ScenarioDefinition definition_{"transport", "test", nullptr, nullptr};
  std::filesystem::path dir_;
};

TEST_F(Run, WritesMetricsSummaryTrajectoryAndFields) {
  ScenarioConfig c = config("a");
  c.trajectory = true;
  c.fields = true;
  const RunResult result = runScenario(definition_, c, nullptr);
  EXPECT_FALSE(result.interrupted);
  const std::filesystem::path out = c.out_dir;

  std::istringstream metrics(readAll(out / "metrics.csv"));
  std::string header;
  std::getline(metrics, header);
  EXPECT_EQ(header,
            "t,l2_error,mass,mean_speed,max_speed,mean_target_speed,limited_fraction,contacts,max_overlap,"
            "sw2_m,region_robot_fraction,region_target_mass,l2_error_reference,engine_contacts,engine_max_overlap");
  int rows = 0;
  for (std::string line; std::getline(metrics, line);) ++rows;
  EXPECT_EQ(rows, 11);  // t = 0, 0.1, ..., 1.0

  const std::string summary = readAll(out / "summary.json");
  for (const char* key : {"\"realtime_factor\"", "\"wall_seconds\"", "\"l2_error_initial\"", "\"l2_error_final\"",
                          "\"profile\"", "\"physics\"", "\"total\"", "\"substeps\"", "\"velocity-iterations\"",
                          "\"interrupted\": false"})
    EXPECT_NE(summary.find(key), std::string::npos) << key;

  std::istringstream trajectory(readAll(out / "trajectory.csv"));
  std::getline(trajectory, header);
  EXPECT_EQ(header, "t,id,x,y,vx,vy");
  rows = 0;
  for (std::string line; std::getline(trajectory, line);) ++rows;
  EXPECT_EQ(rows, 11 * 256);

  // p_hat.npy holds (11, 64, 64) float64 after a 128-byte header.
  EXPECT_EQ(std::filesystem::file_size(out / "fields" / "p_hat.npy"), 128u + 11u * 64u * 64u * 8u);
  EXPECT_NE(readAll(out / "fields" / "p_hat.npy").find("(11, 64, 64)"), std::string::npos);
  EXPECT_TRUE(std::filesystem::exists(out / "fields" / "t.npy"));
  EXPECT_TRUE(std::filesystem::exists(out / "fields" / "grid.json"));
  EXPECT_TRUE(std::filesystem::exists(out / "error.png"));
}

TEST_F(Run, SameSeedAndFlagsGiveIdenticalMetrics) {
  for (std::string physics : {"box2d", "ideal"}) {
    ScenarioConfig a = config("a"), b = config("b"), other = config("c");
    a.plant = b.plant = other.plant = physics;
    other.seed = 99;
    runScenario(definition_, a, nullptr);
    runScenario(definition_, b, nullptr);
    runScenario(definition_, other, nullptr);
    const std::string metrics_a = readAll(std::filesystem::path(a.out_dir) / "metrics.csv");
    EXPECT_EQ(metrics_a, readAll(std::filesystem::path(b.out_dir) / "metrics.csv"));
    EXPECT_NE(metrics_a, readAll(std::filesystem::path(other.out_dir) / "metrics.csv"));
  }
}

TEST_F(Run, StopSignalFinishesThePeriodAndFlushes) {
  ScenarioConfig c = config("stopped");
  const std::atomic<int> stop{2};  // as if SIGINT arrived before the first period
  const RunResult result = runScenario(definition_, c, &stop);
  EXPECT_TRUE(result.interrupted);
  const std::string summary = readAll(std::filesystem::path(c.out_dir) / "summary.json");
  EXPECT_NE(summary.find("\"interrupted\": true"), std::string::npos);
  EXPECT_NE(readAll(std::filesystem::path(c.out_dir) / "metrics.csv").find("\n0.000000,"), std::string::npos);
}

TEST_F(Run, BadTargetFailsBeforeAnyOutput) {
  ScenarioConfig c = config("bad");
  c.target = "image:/nonexistent/target.png";
  EXPECT_THROW(runScenario(definition_, c, nullptr), InputError);
  EXPECT_FALSE(std::filesystem::exists(c.out_dir));
}

}  // namespace
}  // namespace swarm::scenario

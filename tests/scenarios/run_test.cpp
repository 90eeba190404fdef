#include "sections.hpp"
#include <swarm/scenario/run.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <vector>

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
    c.params<SwarmParams>().robots = 256;
    c.params<TimeParams>().duration_s = 1.0;
    c.params<OutputParams>().quiet = true;
    c.params<OutputParams>().out_dir = (dir_ / name).string();
    return c;
  }
  ScenarioDefinition definition_{"transport", "test", {}, nullptr, nullptr};
  std::filesystem::path dir_;
};

TEST_F(Run, WritesMetricsSummaryTrajectoryAndFields) {
  ScenarioConfig c = config("a");
  c.params<OutputParams>().trajectory = true;
  c.params<OutputParams>().fields = true;
  const RunResult result = runScenario(definition_, c, nullptr);
  EXPECT_FALSE(result.interrupted);
  const std::filesystem::path out = c.params<OutputParams>().out_dir;

  std::istringstream metrics(readAll(out / "metrics.csv"));
  std::string header;
  std::getline(metrics, header);
  EXPECT_EQ(header,
            "t,l2_error,mass,mean_speed,max_speed,mean_target_speed,limited_fraction,contacts,max_overlap,"
            "sw2_m,region_robot_fraction,region_target_mass,l2_error_reference,engine_contacts,engine_max_overlap,"
            "hellinger,total_variation,path_length_m,effort_m2_per_s");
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

// A .npy file's float64 data (C order) and shape, read from its own header.
std::vector<double> readNpy(const std::filesystem::path& path, std::vector<long>& shape) {
  const std::string bytes = readAll(path);
  if (bytes.size() < 10 || bytes.compare(0, 6, "\x93NUMPY") != 0) return {};
  const std::size_t header_length = static_cast<unsigned char>(bytes[8]) | (static_cast<unsigned char>(bytes[9]) << 8);
  const std::string header = bytes.substr(10, header_length);
  EXPECT_NE(header.find("'descr': '<f8'"), std::string::npos) << header;
  shape.clear();
  std::istringstream dims(header.substr(header.find('(') + 1, header.find(')') - header.find('(') - 1));
  for (std::string dim; std::getline(dims, dim, ',');)
    if (dim.find_first_of("0123456789") != std::string::npos) shape.push_back(std::stol(dim));
  std::vector<double> data((bytes.size() - 10 - header_length) / sizeof(double));
  std::memcpy(data.data(), bytes.data() + 10 + header_length, data.size() * sizeof(double));
  return data;
}

// The outputs of one run agree with each other: each metrics.csv row is what the fields and the
// trajectory written at the same sample give (l2 error and mass recomputed from p_hat.npy and
// p_star.npy, mean and largest speed from trajectory.csv's velocities, the time from t.npy), and
// summary.json's first and last errors are the first and last rows'. Tolerances: the printed digits
// (%.9g for metrics, %.6g for trajectory velocities, %.6f for times).
TEST_F(Run, OutputsAgreeWithEachOther) {
  ScenarioConfig c = config("consistent");
  c.params<OutputParams>().trajectory = true;
  c.params<OutputParams>().fields = true;
  runScenario(definition_, c, nullptr);
  const std::filesystem::path out = c.params<OutputParams>().out_dir;
  std::vector<long> shape, t_shape, star_shape;
  const std::vector<double> p_hat = readNpy(out / "fields" / "p_hat.npy", shape);
  const std::vector<double> p_star = readNpy(out / "fields" / "p_star.npy", star_shape);
  const std::vector<double> t = readNpy(out / "fields" / "t.npy", t_shape);
  ASSERT_EQ(shape, (std::vector<long>{11, 64, 64}));
  ASSERT_EQ(star_shape, shape);
  ASSERT_EQ(t_shape, std::vector<long>{11});
  const control::Grid grid{64, 64, 1.0, 1.0};

  // Trajectory: per sample time, the mean and largest speed of its 256 rows.
  std::vector<double> mean_speed, max_speed;
  std::istringstream trajectory(readAll(out / "trajectory.csv"));
  std::string line;
  std::getline(trajectory, line);
  int rows = 0;
  while (std::getline(trajectory, line)) {
    double time = 0, x = 0, y = 0, vx = 0, vy = 0;
    long id = 0;
    ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%ld,%lf,%lf,%lf,%lf", &time, &id, &x, &y, &vx, &vy), 6) << line;
    ASSERT_EQ(id, rows % 256);
    if (id == 0) mean_speed.push_back(0.0), max_speed.push_back(0.0);
    mean_speed.back() += std::hypot(vx, vy) / 256.0;
    max_speed.back() = std::max(max_speed.back(), std::hypot(vx, vy));
    ++rows;
  }
  ASSERT_EQ(mean_speed.size(), 11u);

  std::istringstream metrics(readAll(out / "metrics.csv"));
  std::getline(metrics, line);
  std::vector<double> l2;
  for (std::size_t k = 0; std::getline(metrics, line); ++k) {
    ASSERT_LT(k, 11u);
    double time = 0, error = 0, mass = 0, mean = 0, max = 0;
    ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf,%lf", &time, &error, &mass, &mean, &max), 5) << line;
    GridField estimate(64, 64), target(64, 64);
    for (int iy = 0; iy < 64; ++iy)
      for (int ix = 0; ix < 64; ++ix) {
        estimate(iy, ix) = p_hat[k * 4096 + static_cast<std::size_t>(iy * 64 + ix)];
        target(iy, ix) = p_star[k * 4096 + static_cast<std::size_t>(iy * 64 + ix)];
      }
    EXPECT_NEAR(time, t[k], 1e-6) << "sample " << k;
    EXPECT_NEAR(time, 0.1 * static_cast<double>(k), 1e-6) << "sample " << k;
    EXPECT_NEAR(error, control::l2Distance(grid, estimate, target), 1e-8 * error) << "sample " << k;
    EXPECT_NEAR(mass, control::integrate(grid, estimate), 1e-8) << "sample " << k;
    EXPECT_NEAR(mean, mean_speed[k], 1e-5 * mean + 1e-12) << "sample " << k;
    EXPECT_NEAR(max, max_speed[k], 1e-5 * max + 1e-12) << "sample " << k;
    l2.push_back(error);
  }
  ASSERT_EQ(l2.size(), 11u);
  EXPECT_GT(mean_speed.back(), 0.0);
  const std::string summary = readAll(out / "summary.json");
  EXPECT_NEAR(findJsonNumber(summary, "l2_error_initial").value_or(-1), l2.front(), 1e-8 * l2.front());
  EXPECT_NEAR(findJsonNumber(summary, "l2_error_final").value_or(-1), l2.back(), 1e-8 * l2.back());
}

TEST_F(Run, SameSeedAndFlagsGiveIdenticalMetrics) {
  for (std::string physics : {"box2d", "ideal", "diff-drive", "double-integrator"}) {
    ScenarioConfig a = config("a"), b = config("b"), other = config("c");
    a.params<ModelParams>().plant = b.params<ModelParams>().plant = other.params<ModelParams>().plant = physics;
    other.params<TimeParams>().seed = 99;
    runScenario(definition_, a, nullptr);
    runScenario(definition_, b, nullptr);
    runScenario(definition_, other, nullptr);
    const std::string metrics_a = readAll(std::filesystem::path(a.params<OutputParams>().out_dir) / "metrics.csv");
    EXPECT_EQ(metrics_a, readAll(std::filesystem::path(b.params<OutputParams>().out_dir) / "metrics.csv"));
    EXPECT_NE(metrics_a, readAll(std::filesystem::path(other.params<OutputParams>().out_dir) / "metrics.csv"));
  }
}

TEST_F(Run, StopSignalFinishesThePeriodAndFlushes) {
  ScenarioConfig c = config("stopped");
  const std::atomic<int> stop{2};  // as if SIGINT arrived before the first period
  const RunResult result = runScenario(definition_, c, &stop);
  EXPECT_TRUE(result.interrupted);
  const std::string summary = readAll(std::filesystem::path(c.params<OutputParams>().out_dir) / "summary.json");
  EXPECT_NE(summary.find("\"interrupted\": true"), std::string::npos);
  EXPECT_NE(readAll(std::filesystem::path(c.params<OutputParams>().out_dir) / "metrics.csv").find("\n0.000000,"), std::string::npos);
}

TEST_F(Run, BadTargetFailsBeforeAnyOutput) {
  ScenarioConfig c = config("bad");
  setParameter(c, "target", "image:/nonexistent/target.png", "test");
  EXPECT_THROW(runScenario(definition_, c, nullptr), InputError);
  EXPECT_FALSE(std::filesystem::exists(c.params<OutputParams>().out_dir));
}

// Plants with headings add a theta column to trajectory.csv; the others keep the six columns.
TEST_F(Run, TrajectoryHasThetaWhereThePlantHasHeadings) {
  for (std::string plant : {"diff-drive", "box2d"}) {
    ScenarioConfig c = config(plant);
    c.params<ModelParams>().plant = plant;
    c.params<OutputParams>().trajectory = true;
    c.params<TimeParams>().duration_s = 0.2;
    runScenario(definition_, c, nullptr);
    std::istringstream lines(readAll(std::filesystem::path(c.params<OutputParams>().out_dir) / "trajectory.csv"));
    std::string header, first;
    std::getline(lines, header);
    std::getline(lines, first);
    const bool headings = plant == "diff-drive";
    EXPECT_EQ(header, headings ? "t,id,x,y,vx,vy,theta" : "t,id,x,y,vx,vy");
    EXPECT_EQ(std::count(first.begin(), first.end(), ','), headings ? 6 : 5) << first;
  }
}

}  // namespace
}  // namespace swarm::scenario

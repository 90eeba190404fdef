#include <swarm/scenario/config.hpp>
#include <swarm/scenario/run.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

namespace swarm::scenario {
namespace {

ScenarioDefinition testDefinition() {
  ScenarioDefinition definition;
  definition.name = "test";
  definition.description = "test scenario";
  return definition;
}

ParsedCommandLine parse(std::vector<std::string> args) {
  args.insert(args.begin(), "test");
  std::vector<const char*> argv;
  for (const auto& a : args) argv.push_back(a.c_str());
  return parseCommandLine(testDefinition(), static_cast<int>(argv.size()), argv.data());
}

std::string errorOf(std::vector<std::string> args) {
  try {
    parse(std::move(args));
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

TEST(Config, DefaultsAreThePapers) {
  const ScenarioConfig c = parse({}).config;
  EXPECT_EQ(c.robots, 1024);
  EXPECT_DOUBLE_EQ(c.sigma_m2_per_s, 0.0005);
  EXPECT_DOUBLE_EQ(c.alpha_m2_per_s, 0.03);
  EXPECT_DOUBLE_EQ(c.bandwidth_m, 0.045);
  EXPECT_EQ(c.grid_nx, 64);
  EXPECT_EQ(c.grid_ny, 64);
  EXPECT_DOUBLE_EQ(c.dt_s, 0.02);
  EXPECT_DOUBLE_EQ(c.radius_m, 0.005);
  EXPECT_EQ(c.physics, PhysicsMode::Box2d);
  EXPECT_EQ(c.outputDirectory(), "out/test");
}

TEST(Config, FlagsInBothFormsAndSwitches) {
  const ScenarioConfig c = parse({"--robots", "200", "--alpha=0.05", "--grid", "32x48", "--trajectory",
                                  "--physics", "ideal", "--max-speed", "inf", "--controller", "none"})
                               .config;
  EXPECT_EQ(c.robots, 200);
  EXPECT_DOUBLE_EQ(c.alpha_m2_per_s, 0.05);
  EXPECT_EQ(c.grid_nx, 32);
  EXPECT_EQ(c.grid_ny, 48);
  EXPECT_TRUE(c.trajectory);
  EXPECT_EQ(c.physics, PhysicsMode::Ideal);
  EXPECT_EQ(c.controller, ControllerMode::None);
  EXPECT_TRUE(std::isinf(c.max_speed_m_per_s));
}

TEST(Config, UnknownFlagSuggestsTheNearestName) {
  const std::string message = errorOf({"--alpah", "0.1"});
  EXPECT_NE(message.find("--alpah"), std::string::npos) << message;
  EXPECT_NE(message.find("did you mean 'alpha'"), std::string::npos) << message;
}

TEST(Config, OutOfRangeNamesKeyValueAndRange) {
  const std::string message = errorOf({"--alpha", "-1"});
  EXPECT_NE(message.find("alpha"), std::string::npos) << message;
  EXPECT_NE(message.find("-1"), std::string::npos) << message;
  EXPECT_NE(message.find("> 0"), std::string::npos) << message;
  EXPECT_NE(errorOf({"--sigma", "nan"}).find("sigma"), std::string::npos);
  EXPECT_NE(errorOf({"--bandwidth", "inf"}).find("infinity is not allowed"), std::string::npos);
  EXPECT_NE(errorOf({"--robots", "0"}).find("[1, 2000000000]"), std::string::npos);
  EXPECT_NE(errorOf({"--robots", "-5"}).find("robots"), std::string::npos);
  EXPECT_NE(errorOf({"--dt", "0"}).find("dt"), std::string::npos);
  EXPECT_NE(errorOf({"--substeps", "0"}).find("substeps"), std::string::npos);
  EXPECT_NE(errorOf({"--physics", "bullet"}).find("box2d or ideal"), std::string::npos);
  EXPECT_NE(errorOf({"--size", "641x480"}).find("even"), std::string::npos);
  EXPECT_NE(errorOf({"--robots"}).find("needs a value"), std::string::npos);
}

TEST(Config, SetOverridesFlagsAndUnderscoresAreAccepted) {
  const ScenarioConfig c = parse({"--set", "max_speed=0.25", "--max-speed", "0.1"}).config;
  EXPECT_DOUBLE_EQ(c.max_speed_m_per_s, 0.25);
  EXPECT_NE(errorOf({"--set", "bogus=1"}).find("unknown parameter 'bogus'"), std::string::npos);
  EXPECT_NE(errorOf({"--set", "novalue"}).find("KEY=VALUE"), std::string::npos);
}

class ConfigFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("swarm_config_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string write(const std::string& text) {
    const auto path = (dir_ / "scenario.toml").string();
    std::ofstream(path) << text;
    return path;
  }
  std::filesystem::path dir_;
};

TEST_F(ConfigFile, FlagsOverrideTheFileWhereverTheyStand) {
  const std::string path = write("robots = 300\nalpha = 0.04\nmax-speed = \"inf\"\ntrajectory = true\n");
  const ScenarioConfig c = parse({"--robots", "10", "--config", path}).config;
  EXPECT_EQ(c.robots, 10);
  EXPECT_DOUBLE_EQ(c.alpha_m2_per_s, 0.04);
  EXPECT_TRUE(std::isinf(c.max_speed_m_per_s));
  EXPECT_TRUE(c.trajectory);
}

TEST_F(ConfigFile, UnknownKeyNamesFileKeyAndSuggestion) {
  const std::string path = write("bandwith = 0.05\n");
  const std::string message = errorOf({"--config", path});
  EXPECT_NE(message.find(path), std::string::npos) << message;
  EXPECT_NE(message.find("bandwith"), std::string::npos) << message;
  EXPECT_NE(message.find("did you mean 'bandwidth'"), std::string::npos) << message;
}

TEST_F(ConfigFile, SyntaxErrorNamesTheLine) {
  const std::string path = write("robots = 10\nalpha = = 3\n");
  const std::string message = errorOf({"--config", path});
  EXPECT_NE(message.find("line 2"), std::string::npos) << message;
}

TEST_F(ConfigFile, MissingFileIsAnError) {
  EXPECT_NE(errorOf({"--config", (dir_ / "absent.toml").string()}).find("cannot be opened"), std::string::npos);
}

TEST_F(ConfigFile, PrintConfigRoundTrips) {
  const ParsedCommandLine first = parse({"--robots", "77", "--grid", "40x30", "--max-speed", "inf",
                                         "--figure-times", "0,2.5,5", "--target", "ring", "--print-config"});
  ASSERT_TRUE(first.exit_now);
  const std::string path = write(first.printed);
  const ParsedCommandLine second = parse({"--config", path, "--print-config"});
  EXPECT_EQ(first.printed, second.printed);
  EXPECT_EQ(second.config.robots, 77);
  EXPECT_EQ(second.config.grid_ny, 30);
  ASSERT_EQ(second.config.figure_times_s.size(), 3u);
  EXPECT_DOUBLE_EQ(second.config.figure_times_s[1], 2.5);
}

TEST(Config, CrossFieldValidation) {
  ScenarioConfig c;
  c.radius_m = 0.6;
  EXPECT_THROW(validateConfig(c), InputError);
  c = ScenarioConfig{};
  c.bandwidth_m = 0.001;
  const auto warnings = validateConfig(c);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("smaller than one grid cell"), std::string::npos);
  c = ScenarioConfig{};
  c.robots = 2'000'000'000;
  c.physics = PhysicsMode::Box2d;
  try {
    validateConfig(c);
    FAIL() << "expected a memory error";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("GiB"), std::string::npos);
  }
}

}  // namespace
}  // namespace swarm::scenario

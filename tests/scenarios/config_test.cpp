#include "sections.hpp"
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
  EXPECT_EQ(c.params<SwarmParams>().robots, 1024);
  EXPECT_DOUBLE_EQ(c.params<ModelParams>().sigma_m2_per_s, 0.0005);
  EXPECT_DOUBLE_EQ(c.params<PaperLawParams>().alpha_m2_per_s, 0.03);
  EXPECT_DOUBLE_EQ(c.params<DensityKernelParams>().bandwidth_m, 0.045);
  EXPECT_EQ(c.params<ModelParams>().grid_nx, 64);
  EXPECT_EQ(c.params<ModelParams>().grid_ny, 64);
  EXPECT_DOUBLE_EQ(c.params<TimeParams>().dt_s, 0.02);
  EXPECT_DOUBLE_EQ(c.params<SwarmParams>().radius_m, 0.005);
  EXPECT_EQ(c.params<ModelParams>().plant, "box2d");
  EXPECT_EQ(outputDirectory(c), "out/test");
}

TEST(Config, FlagsInBothFormsAndSwitches) {
  const ScenarioConfig c = parse({"--robots", "200", "--alpha=0.05", "--grid", "32x48", "--trajectory",
                                  "--physics", "ideal", "--max-speed", "inf", "--controller", "none"})
                               .config;
  EXPECT_EQ(c.params<SwarmParams>().robots, 200);
  EXPECT_DOUBLE_EQ(c.params<PaperLawParams>().alpha_m2_per_s, 0.05);
  EXPECT_EQ(c.params<ModelParams>().grid_nx, 32);
  EXPECT_EQ(c.params<ModelParams>().grid_ny, 48);
  EXPECT_TRUE(c.params<OutputParams>().trajectory);
  EXPECT_EQ(c.params<ModelParams>().plant, "ideal");
  EXPECT_EQ(c.params<ModelParams>().controller, "none");
  EXPECT_TRUE(std::isinf(c.params<ModelParams>().max_speed_m_per_s));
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
  EXPECT_NE(errorOf({"--physics", "bullet"}).find("box2d, ideal, diff-drive or double-integrator"), std::string::npos);
  EXPECT_NE(errorOf({"--size", "641x480"}).find("even"), std::string::npos);
  EXPECT_NE(errorOf({"--robots"}).find("needs a value"), std::string::npos);
}

TEST(Config, SetOverridesFlagsAndUnderscoresAreAccepted) {
  const ScenarioConfig c = parse({"--set", "max_speed=0.25", "--max-speed", "0.1"}).config;
  EXPECT_DOUBLE_EQ(c.params<ModelParams>().max_speed_m_per_s, 0.25);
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
  EXPECT_EQ(c.params<SwarmParams>().robots, 10);
  EXPECT_DOUBLE_EQ(c.params<PaperLawParams>().alpha_m2_per_s, 0.04);
  EXPECT_TRUE(std::isinf(c.params<ModelParams>().max_speed_m_per_s));
  EXPECT_TRUE(c.params<OutputParams>().trajectory);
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
  EXPECT_EQ(second.config.params<SwarmParams>().robots, 77);
  EXPECT_EQ(second.config.params<ModelParams>().grid_ny, 30);
  ASSERT_EQ(second.config.params<RenderParams>().figure_times_s.size(), 3u);
  EXPECT_DOUBLE_EQ(second.config.params<RenderParams>().figure_times_s[1], 2.5);
}

TEST(Config, CrossFieldValidation) {
  ScenarioConfig c;
  c.params<SwarmParams>().radius_m = 0.6;
  EXPECT_THROW(validateConfig(c), InputError);
  c = ScenarioConfig{};
  c.params<DensityKernelParams>().bandwidth_m = 0.001;  // under a quarter cell: the estimate loses the swarm (issue 17)
  EXPECT_THROW(validateConfig(c), InputError);
  c.params<DensityKernelParams>().bandwidth_m = 0.005;  // under one cell, over a quarter: spiky, but an estimate
  const auto warnings = withoutSoftContactWarning(validateConfig(c));
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("smaller than one grid cell"), std::string::npos);
  c = ScenarioConfig{};
  c.params<SwarmParams>().robots = 2'000'000'000;
  c.params<ModelParams>().plant = "box2d";
  try {
    validateConfig(c);
    FAIL() << "expected a memory error";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("GiB"), std::string::npos);
  }
}

// applyConfigText is applyConfigFile without the file: same parsing, same messages.
TEST(Config, ConfigTextReadsLikeAFile) {
  ScenarioConfig c;
  applyConfigText(c, "robots = 12\nmax_speed = \"inf\"\n", "inline.toml");
  EXPECT_EQ(c.params<SwarmParams>().robots, 12);
  EXPECT_TRUE(std::isinf(c.params<ModelParams>().max_speed_m_per_s));
  try {
    applyConfigText(c, "robots = 10\nalpha = = 3\n", "inline.toml");
    FAIL() << "expected a syntax error";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("'inline.toml', line 2"), std::string::npos) << error.what();
  }
}

// Found by config_fuzz: a string value holding a control character (here "\r", legal as an escape in
// the TOML file) was printed raw by --print-config, which TOML forbids, so --config could not read it back.
TEST(Config, PrintConfigEscapesControlCharacters) {
  ScenarioConfig c;
  applyConfigText(c, "out = \"run\\r1\\tx\\u007F\"\n", "fuzz.toml");
  ASSERT_EQ(c.params<OutputParams>().out_dir, "run\r1\tx\x7F");
  const std::string printed = formatConfigToml(c);
  ScenarioConfig reread;
  ASSERT_NO_THROW(applyConfigText(reread, printed, "printed.toml")) << printed;
  EXPECT_EQ(reread.params<OutputParams>().out_dir, c.params<OutputParams>().out_dir);
  EXPECT_EQ(formatConfigToml(reread), printed);
}

TEST(Config, SuiteParametersParseAndValidate) {
  ScenarioConfig c;
  setParameter(c, "fail-mode", "vanish", "--set");
  EXPECT_EQ(c.params<FailureParams>().fail_mode, FailMode::Vanish);
  EXPECT_THROW(setParameter(c, "fail-mode", "explode", "--set"), InputError);
  EXPECT_THROW(setParameter(c, "fail-fraction", "1.5", "--set"), InputError);
  EXPECT_THROW(setParameter(c, "obstacle-layout", "maze", "--set"), InputError);
  setParameter(c, "obstacle-layout", "pillars", "--set");
  EXPECT_EQ(c.params<ObstacleParams>().layout, "pillars");
  setParameter(c, "feasible-target", "true", "--set");
  EXPECT_TRUE(c.params<TargetParams>().feasible);
  try {
    setParameter(c, "targets", "ring@5", "--targets");
    FAIL() << "a sequence not starting at 0 was accepted";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("first target must start at 0"), std::string::npos) << error.what();
  }

  // Relations: second radius against the arena, relay vs moving blob, gaps against the arena.
  ScenarioConfig mixed;
  mixed.params<SwarmParams>().fraction_b = 0.5;
  mixed.params<SwarmParams>().radius_b_m = 0.6;
  EXPECT_THROW(validateConfig(mixed), InputError);
  mixed.params<SwarmParams>().fraction_b = 0.0;  // the second radius is unused then
  EXPECT_NO_THROW(validateConfig(mixed));
  // A parameter of a part the run does not use, set by hand: a warning names the part and the flag.
  ScenarioConfig unused;
  setParameters(unused, {{"target-schedule", "relay"}, {"moving-blob-period", "5"}, {"duration", "40"}});
  const auto unused_warnings = withoutSoftContactWarning(validateConfig(unused));
  ASSERT_EQ(unused_warnings.size(), 1u);
  EXPECT_NE(unused_warnings[0].find("moving-blob-period = 5.0 is a parameter of target schedule 'moving-blob'"),
            std::string::npos) << unused_warnings[0];
  EXPECT_NE(unused_warnings[0].find("--target-schedule moving-blob"), std::string::npos) << unused_warnings[0];
  setParameter(unused, "moving-blob-period", "20", "test");  // its default: nothing to say
  EXPECT_TRUE(withoutSoftContactWarning(validateConfig(unused)).empty());
  ScenarioConfig gaps;
  gaps.params<ObstacleParams>().layout = "gap-wall";
  gaps.params<ObstacleParams>().gap_width_m = 0.4;
  EXPECT_THROW(validateConfig(gaps), InputError);
  gaps.params<ObstacleParams>().gap_width_m = 0.008;  // narrower than a robot: a warning
  EXPECT_FALSE(withoutSoftContactWarning(validateConfig(gaps)).empty());
  ScenarioConfig late;
  late.params<FailureParams>().fail_fraction = 0.1;
  late.params<FailureParams>().fail_time_s = 100.0;
  const auto warnings = withoutSoftContactWarning(validateConfig(late));
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("no robot fails"), std::string::npos);
}

// --- issue 25: no crash, no hang and no silent wrong result on any input ---------------------------

// The message of validateConfig for these parameters ("" when it accepts them).
std::string validationError(std::initializer_list<std::pair<const char*, std::string>> values) {
  ScenarioConfig c;
  try {
    setParameters(c, values);
    validateConfig(c);
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

// Item 1: every size a run derives is bounded before anything is sized from it. A 1e8 m x 1 m arena
// crashed SlicedWasserstein::setTarget, 1e5 m hung, 1e6 m failed with a raw std::vector error.
TEST(Validation, DerivedSizesAreRefusedUpFrontNamingTheParameterAndTheLimit) {
  for (const char* width : {"1e4", "1e5", "1e6", "1e8"})
    for (const char* plant : {"box2d", "ideal"}) {
      const std::string message = validationError({{"robots", "10"}, {"duration", "0.1"}, {"plant", plant},
                                                    {"arena-width", width}, {"arena-height", "1"}});
      EXPECT_FALSE(message.empty()) << width << " " << plant;
      EXPECT_TRUE(contains(message, std::string(plant) == "box2d" ? "robot radii" : "bandwidth")) << message;
    }
  // The kernel fits the grid here, but the sliced distance's projections of a 4096 m x 1 m arena in
  // bins of a quarter of a 0.24 mm cell side would need 1e9 counters: refused, naming the limit.
  const std::string sliced = validationError({{"plant", "ideal"}, {"arena-width", "4096"}, {"arena-height", "1"},
                                              {"grid", "4096"}, {"bandwidth", "0.25"}, {"reference-bandwidth", "0.25"}});
  EXPECT_TRUE(contains(sliced, "sliced Wasserstein")) << sliced;
  EXPECT_TRUE(contains(sliced, "2.68e+08 allowed")) << sliced;
  EXPECT_TRUE(contains(sliced, "evaluation-metrics = false")) << sliced;
  EXPECT_EQ(validationError({{"plant", "ideal"}, {"arena-width", "4096"}, {"arena-height", "1"}, {"grid", "4096"},
                             {"bandwidth", "0.25"}, {"evaluation-metrics", "false"}}),
            "");
  // The evaluation's reference kernel is checked like the estimator's.
  const std::string reference = validationError({{"plant", "ideal"}, {"arena-width", "40"}, {"arena-height", "1"},
                                                 {"grid", "64x8"}, {"bandwidth", "0.2"}});
  EXPECT_TRUE(contains(reference, "reference-bandwidth (0: 0.045 m x sqrt(arena area / 1 m^2)) = 0.2846")) << reference;
  // Each robot's own estimate of a distributed estimator counts against memory like the robots do:
  // 5e7 robots of 1,700 modes need 1.3 TB (the robots alone 10 GB, so on a small machine those first).
  const std::string modes = validationError({{"plant", "ideal"}, {"estimator", "consensus"}, {"robots", "50000000"},
                                             {"controller", "feedback-local"}, {"consensus-modes", "1e-9"}});
  EXPECT_TRUE(contains(modes, "each robot's own estimate") || contains(modes, "robots = 50000000")) << modes;
  EXPECT_TRUE(contains(modes, "GiB")) << modes;
}

// Item 9: the quarter-cell rule looks at both sides of a cell.
TEST(Validation, TheBandwidthIsCheckedAgainstBothCellSides) {
  const std::string wide = validationError({{"arena-width", "100"}, {"arena-height", "1"}, {"plant", "ideal"}});
  EXPECT_TRUE(contains(wide, "less than a quarter of a grid cell's larger side")) << wide;
  EXPECT_TRUE(contains(wide, "no bandwidth works with this grid and arena")) << wide;
  const std::string thin = validationError({{"grid", "2x4096"}});
  EXPECT_TRUE(contains(thin, "must lie in [0.125, 0.25] m")) << thin;
  const std::string consensus = validationError({{"grid", "2x4096"}, {"estimator", "consensus"},
                                                 {"controller", "feedback-local"}});
  EXPECT_TRUE(contains(consensus, "less than a quarter")) << consensus;  // every user of the kernel
  EXPECT_EQ(validationError({{"grid", "2x4096"}, {"bandwidth", "0.2"}, {"reference-bandwidth", "0.2"}}), "");
}

// Items 2 and 4: what reaches Box2D lies where Box2D is valid (its asserts aborted with exit 134;
// a mass of 1e-300 froze the robots with exit 0); the same values are fine for point robots.
TEST(Validation, ValuesThatReachBox2dAreInItsRangeWithTheReason) {
  for (const char* plant : {"box2d", "diff-drive"}) {
    const std::string tiny = validationError({{"plant", plant}, {"radius", "1e-40"}});
    EXPECT_TRUE(contains(tiny, "Box2D computes in float")) << tiny;
    EXPECT_TRUE(contains(tiny, "robot radii")) << tiny;
    for (const char* mass : {"1e-300", "1e-40", "1e13", "1e99"}) {
      const std::string message = validationError({{"plant", plant}, {"mass", mass}});
      EXPECT_TRUE(contains(message, "robot mass")) << mass << ": " << message;
      EXPECT_TRUE(contains(message, "float")) << message;
    }
  }
  EXPECT_EQ(validationError({{"plant", "ideal"}, {"radius", "1e-40"}}), "");
  EXPECT_EQ(validationError({{"plant", "ideal"}, {"mass", "1e-300"}}), "");
  const std::string mixed = validationError({{"fraction-b", "0.25"}, {"radius-b", "0.0002"}});
  EXPECT_TRUE(contains(mixed, "within a factor 20 of the median")) << mixed;
  // Beyond any physical arena: refused by the range (1e308 and 1e39 overflowed float and double).
  EXPECT_TRUE(contains(validationError({{"arena-width", "1e308"}}), "out of range"));
  EXPECT_TRUE(contains(validationError({{"arena-width", "1e39"}, {"arena-height", "1e39"}, {"bandwidth", "1e38"}}),
                       "out of range"));
  // No number parameter may be large enough for a product of two to overflow (alpha 1e300 was a
  // numerical fault at run time, exit 1).
  const std::string alpha = validationError({{"alpha", "1e300"}});
  EXPECT_TRUE(contains(alpha, "beyond 1e+100 in magnitude")) << alpha;
  EXPECT_EQ(validationError({{"plant", "ideal"}, {"max-speed", "inf"}, {"alpha", "1e100"}}), "");
}

// Item 8: the run length is whole control periods; times between periods are named.
TEST(Validation, TimesBetweenControlPeriodsAreRefusedOrNamed) {
  const std::string duration = validationError({{"duration", "0.05"}});
  EXPECT_TRUE(contains(duration, "not a whole number of control periods")) << duration;
  EXPECT_TRUE(contains(duration, "would simulate 0.06 s")) << duration;
  EXPECT_TRUE(contains(duration, "use duration = 0.04 or 0.06 s")) << duration;
  const auto warningsOf = [](std::initializer_list<std::pair<const char*, std::string>> values) {
    ScenarioConfig c;
    setParameters(c, values);
    std::string text;
    for (const auto& w : withoutSoftContactWarning(validateConfig(c))) text += w + "\n";
    return text;
  };
  const std::string samples = warningsOf({{"sample-interval", "0.07"}});
  EXPECT_TRUE(contains(samples, "sample-interval = 0.07 s is not a multiple of dt = 0.02 s")) << samples;
  EXPECT_TRUE(contains(samples, "t = 0.08 s")) << samples;
  EXPECT_TRUE(contains(samples, "holds the actual times")) << samples;
  EXPECT_EQ(warningsOf({{"sample-interval", "0.1"}, {"duration", "0.1"}}), "");  // 0.1 / 0.02 rounds to 5 exactly enough
  EXPECT_TRUE(contains(warningsOf({{"figure-times", "0,0.05"}}), "figure-times: a snapshot = 0.05 s"));
  EXPECT_TRUE(contains(warningsOf({{"video", "false"}, {"frames", "true"}, {"fps", "30"}}), "1 / fps"));
  EXPECT_EQ(warningsOf({{"frames", "true"}, {"fps", "25"}}), "");
  EXPECT_TRUE(contains(warningsOf({{"target-schedule", "relay"}, {"targets", "two-blobs@0,ring@10.01"}}),
                       "the switch to 'ring' = 10.01 s"));
  EXPECT_TRUE(contains(warningsOf({{"fail-fraction", "0.1"}, {"fail-time", "1.005"}}), "fail-time = 1.005 s"));
}

// Item 12 and its sibling fraction-b: a fraction that rounds to no robot is named.
TEST(Validation, FractionsThatRoundToNoRobotAreNamed) {
  ScenarioConfig c;
  setParameters(c, {{"fail-fraction", "1e-9"}});
  const auto warnings = withoutSoftContactWarning(validateConfig(c));
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_TRUE(contains(warnings[0], "rounds to 0 robots")) << warnings[0];
  ScenarioConfig b;
  setParameters(b, {{"fraction-b", "1e-9"}});
  const auto b_warnings = withoutSoftContactWarning(validateConfig(b));
  ASSERT_EQ(b_warnings.size(), 1u);
  EXPECT_TRUE(contains(b_warnings[0], "rounds to 0 robots of the second type")) << b_warnings[0];
}

// Item 21: the `local` panel and local-robot name what the run has.
TEST(Validation, PanelsShowWhatTheRunHas) {
  const std::string robot = validationError({{"robots", "20"}, {"local-robot", "50"}});
  EXPECT_TRUE(contains(robot, "local-robot = 50: the run has 20 robots (0 to 19)")) << robot;
  const std::string panel = validationError({{"frames", "true"}, {"layout", "swarm,local"}});
  EXPECT_TRUE(contains(panel, "estimator 'kde' does not make")) << panel;
  EXPECT_EQ(validationError({{"frames", "true"}, {"layout", "swarm,local"}, {"estimator", "local-kde"},
                             {"controller", "feedback-local"}}),
            "");
}

// Items 13 and 14: the plants say when their calibration or contacts leave their range.
TEST(Validation, PlantsWarnOutsideTheirCalibratedRange) {
  const auto warningsOf = [](std::initializer_list<std::pair<const char*, std::string>> values) {
    ScenarioConfig c;
    setParameters(c, values);
    std::string text;
    for (const auto& w : validateConfig(c)) text += w + "\n";
    return text;
  };
  const std::string di = warningsOf({{"plant", "double-integrator"}});
  EXPECT_TRUE(contains(di, "di-max-accel = 2.0 m/s^2 clips")) << di;
  EXPECT_TRUE(contains(di, "di-max-accel >= 2.8 m/s^2")) << di;
  EXPECT_FALSE(contains(warningsOf({{"plant", "double-integrator"}, {"di-max-accel", "2.8"}}), "clips"));
  EXPECT_FALSE(contains(warningsOf({{"plant", "double-integrator"}, {"di-max-accel", "inf"}}), "clips"));
  const std::string soft = warningsOf({});
  EXPECT_TRUE(contains(soft, "robots will overlap by up to about 0.2 of their radius")) << soft;
  EXPECT_TRUE(contains(soft, "substeps = 8 brings it to 0.1 r")) << soft;
  EXPECT_FALSE(contains(warningsOf({{"substeps", "8"}}), "will overlap"));
  EXPECT_FALSE(contains(warningsOf({{"plant", "ideal"}}), "will overlap"));
}

// Items 18 and 23: a switch takes true / false after it, as docs/usage.md writes it; INF is infinity.
TEST(Config, SwitchesTakeTrueOrFalseAndInfinityInAnyCase) {
  const ScenarioConfig c = parse({"--evaluation-metrics", "false", "--fields", "false", "--trajectory", "true",
                                  "--quiet", "--max-speed", "INF"})
                               .config;
  EXPECT_FALSE(c.params<EvaluationParams>().enabled);
  EXPECT_FALSE(c.params<OutputParams>().fields);
  EXPECT_TRUE(c.params<OutputParams>().trajectory);
  EXPECT_TRUE(c.params<OutputParams>().quiet);
  EXPECT_TRUE(std::isinf(c.params<ModelParams>().max_speed_m_per_s));
  EXPECT_TRUE(std::isinf(parse({"--max-speed", "Infinity"}).config.params<ModelParams>().max_speed_m_per_s));
  EXPECT_TRUE(contains(errorOf({"--fields", "maybe"}), "unexpected argument 'maybe'"));
  EXPECT_TRUE(contains(errorOf({"--max-speed", "NaN"}), "not a finite number"));
  // The words in any case, as infinity: --fields False was taken for a stray argument.
  const ScenarioConfig words = parse({"--fields", "False", "--trajectory", "TRUE", "--evaluation-metrics=Off"}).config;
  EXPECT_FALSE(words.params<OutputParams>().fields);
  EXPECT_TRUE(words.params<OutputParams>().trajectory);
  EXPECT_FALSE(words.params<EvaluationParams>().enabled);
}

// Gains and substeps are printed as numbers, not as %f (kp = 1e50 printed 51 digits, a 1 ns substep 0.000000).
TEST(Config, UnstableGainsAreNamedWithTheirValues) {
  std::string message;
  try {
    validateConfig(parse({"--kp", "1e50"}).config);
  } catch (const InputError& error) {
    message = error.what();
  }
  EXPECT_TRUE(contains(message, "tracker gains kp = 1e+50 1/s, kd = 0 are unstable at substep 0.005 s")) << message;
}

TEST(Config, TypeBRobotsAreSpreadEvenly) {
  for (const double f : {0.0, 0.1, 0.25, 0.5, 1.0}) {
    int count = 0;
    for (int i = 0; i < 1000; ++i) count += isRobotTypeB(i, f) ? 1 : 0;
    EXPECT_EQ(count, robotsOfTypeB(1000, f)) << f;
    EXPECT_EQ(count, static_cast<int>(std::lround(1000 * f))) << f;
  }
}

}  // namespace
}  // namespace swarm::scenario

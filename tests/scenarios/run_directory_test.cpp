// One run per output directory, one writer per output directory (run_directory.hpp).
#include <swarm/common/types.hpp>
#include <swarm/scenario/outputs.hpp>
#include <swarm/scenario/recorder.hpp>
#include <swarm/scenario/run.hpp>
#include <swarm/scenario/run_directory.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <set>
#include <unistd.h>

namespace swarm::scenario {
namespace {

namespace fs = std::filesystem;

std::string readAll(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

class RunDirectory : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("swarm_run_directory_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::vector<fs::path> staleDirectories() const {
    std::vector<fs::path> stale;
    for (const auto& entry : fs::directory_iterator(dir_))
      if (entry.path().filename().string().rfind("stale-", 0) == 0) stale.push_back(entry.path());
    return stale;
  }
  fs::path dir_;
};

TEST_F(RunDirectory, ASecondWriterIsRefusedNamingTheDirectoryAndThePid) {
  const OutputDirectoryLock first(dir_.string());
  try {
    const OutputDirectoryLock second(dir_.string());  // flock: another open of the file conflicts
    FAIL() << "the second lock was granted";
  } catch (const InputError& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find(dir_.string()), std::string::npos) << message;
    EXPECT_NE(message.find("in use by another run (pid " + std::to_string(::getpid())), std::string::npos) << message;
  }
}

TEST_F(RunDirectory, TheLockIsFreeOnceItsHolderEnds) {
  { const OutputDirectoryLock first(dir_.string()); }
  EXPECT_NO_THROW(const OutputDirectoryLock again(dir_.string()));
}

TEST_F(RunDirectory, AnEarlierRunMovesAsideWholeAndOtherFilesStay) {
  fs::create_directories(dir_ / "frames");
  std::ofstream(dir_ / "summary.json") << "{\"interrupted\": false}";
  std::ofstream(dir_ / "metrics.csv") << "t\n0\n";
  std::ofstream(dir_ / "frames" / "frame_000000.png") << "png";
  std::ofstream(dir_ / "summary.json.tmp") << "half";
  std::ofstream(dir_ / "notes.txt") << "mine";  // not a run output: the user's, left alone
  {
    RunManifest earlier(dir_.string(), "transport", {"--robots", "300"}, {});
    earlier.finish(RunState::Complete, 0);
  }
  const OutputDirectoryLock lock(dir_.string());
  RunManifest manifest(dir_.string(), "transport", {"--robots", "2000"}, scenarioRunOutputs());
  const auto stale = staleDirectories();
  ASSERT_EQ(stale.size(), 1u);
  EXPECT_EQ(manifest.staleDirectory(), stale[0].string());
  for (const char* moved : {"summary.json", "metrics.csv", "frames/frame_000000.png", "summary.json.tmp", "run.json"}) {
    EXPECT_TRUE(fs::exists(stale[0] / moved)) << moved;
    if (std::string(moved) != "run.json") {  // run.json is the new run's
      EXPECT_FALSE(fs::exists(dir_ / moved)) << moved;
    }
  }
  EXPECT_EQ(readRunManifest(stale[0].string())->arguments, (std::vector<std::string>{"--robots", "300"}));
  EXPECT_TRUE(fs::exists(dir_ / "notes.txt"));
  const auto running = readRunManifest(dir_.string());
  ASSERT_TRUE(running);
  EXPECT_EQ(running->state, "running");
  manifest.finish(RunState::Interrupted, 130, "stopped");
  EXPECT_EQ(readRunManifest(dir_.string())->state, "interrupted");
  EXPECT_NE(readAll(dir_ / "run.json").find("\"exit_code\": 130"), std::string::npos);
}

TEST_F(RunDirectory, ArgumentsRoundTripThroughRunJson) {
  fs::create_directories(dir_);
  const std::vector<std::string> arguments = {"--set", "target=text:\"Hi\"\\n", "tab\there", "line\nbreak", "é", ""};
  RunManifest manifest(dir_.string(), "transport", arguments, {});
  manifest.finish(RunState::Complete, 0);
  const auto record = readRunManifest(dir_.string());
  ASSERT_TRUE(record);
  EXPECT_EQ(record->state, "complete");
  EXPECT_EQ(record->arguments, arguments);
}

TEST_F(RunDirectory, AManifestLeftUnfinishedByAnErrorSaysFailed) {
  fs::create_directories(dir_);
  try {
    RunManifest manifest(dir_.string(), "sweep", {}, {});
    throw std::runtime_error("disk full");
  } catch (const std::runtime_error&) {
  }
  EXPECT_EQ(readRunManifest(dir_.string())->state, "failed");
}

// Every top-level name a run writes is one a later run moves aside: scenarioRunOutputs() is complete.
TEST_F(RunDirectory, ScenarioRunOutputsListsEverythingARunWrites) {
  ScenarioConfig c;
  c.params<SwarmParams>().robots = 64;
  c.params<TimeParams>().duration_s = 0.2;
  c.params<OutputParams>().quiet = true;
  c.params<OutputParams>().trajectory = c.params<OutputParams>().fields = c.params<RenderParams>().frames = true;
  c.params<RenderParams>().fps = 10;
  c.params<RenderParams>().frame_width_px = 64;
  c.params<RenderParams>().frame_height_px = 48;
  c.params<RenderParams>().figure_times_s = {0.0, 0.2};
  c.params<OutputParams>().out_dir = dir_.string();
  runScenario(ScenarioDefinition{"transport", "test", {}, nullptr, nullptr}, c, nullptr);
  const std::vector<std::string>& listed = scenarioRunOutputs();
  const std::set<std::string> known(listed.begin(), listed.end());
  for (const auto& entry : fs::directory_iterator(dir_)) {
    const std::string name = entry.path().filename().string();
    if (name == ".lock") continue;
    EXPECT_TRUE(known.count(name)) << name << " is written by a run but not moved aside by the next";
  }
  EXPECT_EQ(readRunManifest(dir_.string())->state, "complete");
}

TEST_F(RunDirectory, AFailedRunIsMarkedFailedBesideNoSummary) {
  ScenarioConfig c;
  c.params<SwarmParams>().robots = 64;
  c.params<TimeParams>().duration_s = 1.0;
  c.params<OutputParams>().quiet = true;
  c.params<ModelParams>().plant = "ideal";
  c.params<ModelParams>().max_speed_m_per_s = std::numeric_limits<double>::infinity();
  c.params<OutputParams>().out_dir = dir_.string();
  ScenarioConfig good = c;
  runScenario(ScenarioDefinition{"transport", "test", {}, nullptr, nullptr}, good, nullptr);  // an earlier, finished run
  // A numerical fault mid-run (no input makes one: a NaN put into the field after the first period).
  const SimulationSetup fault = [](const std::shared_ptr<Simulation>& simulation) {
    simulation->setStageHookForTesting([](Stage stage, SimulationState& s) {
      if (stage == Stage::Field && s.steps == 1) s.vx_m_per_s(0, 0) = std::nan("");
    });
  };
  EXPECT_THROW(runScenario(ScenarioDefinition{"transport", "test", {}, nullptr, nullptr}, c, nullptr, {}, fault),
               NumericalFault);
  const auto record = readRunManifest(dir_.string());
  ASSERT_TRUE(record);
  EXPECT_EQ(record->state, "failed");
  EXPECT_FALSE(fs::exists(dir_ / "summary.json"));  // never the earlier run's beside this one
  ASSERT_EQ(staleDirectories().size(), 1u);
  EXPECT_TRUE(fs::exists(staleDirectories()[0] / "summary.json"));
}

// Issue 25: a directory holds the outputs of one run of one tool. transport then crowding kept
// transport's summary.json, metrics.csv and error.png beside crowding's complete manifest; the
// reverse kept compare.md, capped/ and uncapped/; transport into a sweep's directory kept sweep.csv
// and runs/. Whatever another tool wrote moves aside; a batch keeps only its own runs to resume.
TEST_F(RunDirectory, WhatAnotherToolWroteMovesAsideAndABatchKeepsOnlyItsOwnRuns) {
  const auto earlier = [&](const std::string& program, std::initializer_list<const char*> files,
                           std::initializer_list<const char*> dirs) {
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    for (const char* d : dirs) fs::create_directories(dir_ / d / "inside");
    for (const char* f : files) std::ofstream(dir_ / f) << "earlier";
    RunManifest(dir_.string(), program, {}, {}).finish(RunState::Complete, 0);
    std::ofstream(dir_ / "notes.txt") << "mine";
  };
  const auto left = [&] {
    std::set<std::string> names;
    for (const auto& entry : fs::directory_iterator(dir_)) names.insert(entry.path().filename().string());
    names.erase(".lock");
    names.erase("notes.txt");  // not a tool's: stays
    for (const auto& stale : staleDirectories()) names.erase(stale.filename().string());
    return names;
  };
  const std::set<std::string> only_manifest{"run.json"};
  const std::vector<std::string> crowding{"run.json", "compare.csv", "compare.md", "uncapped", "capped"};

  earlier("transport", {"summary.json", "metrics.csv", "error.png"}, {"fields"});
  { RunManifest manifest(dir_.string(), "crowding", {}, crowding); }
  EXPECT_EQ(left(), only_manifest);
  ASSERT_EQ(staleDirectories().size(), 1u);
  EXPECT_TRUE(fs::exists(staleDirectories()[0] / "error.png"));
  EXPECT_TRUE(fs::exists(dir_ / "notes.txt"));

  earlier("crowding", {"compare.md", "compare.csv"}, {"capped", "uncapped"});
  { RunManifest manifest(dir_.string(), "transport", {}, scenarioRunOutputs()); }
  EXPECT_EQ(left(), only_manifest);

  earlier("sweep", {"sweep.csv"}, {"runs"});
  { RunManifest manifest(dir_.string(), "transport", {}, scenarioRunOutputs()); }
  EXPECT_EQ(left(), only_manifest);

  earlier("sweep", {"sweep.csv"}, {"runs"});  // the same batch again: it resumes its runs
  { RunManifest manifest(dir_.string(), "sweep", {}, {}); }
  EXPECT_EQ(left(), (std::set<std::string>{"run.json", "runs", "sweep.csv"}));
  EXPECT_TRUE(staleDirectories().empty());

  earlier("sweep", {"sweep.csv"}, {"runs"});  // another batch: a sweep's runs are not its own
  { RunManifest manifest(dir_.string(), "robustness", {}, {}); }
  EXPECT_EQ(left(), only_manifest);
  EXPECT_TRUE(fs::exists(staleDirectories()[0] / "runs" / "inside"));
}

}  // namespace
}  // namespace swarm::scenario

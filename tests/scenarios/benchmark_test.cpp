// The benchmark (scenarios/batch/benchmark.cpp): its argument errors, its statistics against a count
// by hand on runs written here, and a tiny benchmark end to end (files, a refused cell, a restart).
#include <swarm/common/types.hpp>
#include <swarm/scenario/batch.hpp>
#include <swarm/scenario/benchmark.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <unistd.h>

namespace b = swarm::scenario::batch;
namespace fs = std::filesystem;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string lawError(const std::string& text) {
  try {
    b::parseBenchmarkLaws(text, "--laws");
  } catch (const swarm::InputError& e) {
    return e.what();
  }
  return "";
}

std::string axisError(const std::string& text) {
  try {
    b::parseBenchmarkAxis(text, "--axis");
  } catch (const swarm::InputError& e) {
    return e.what();
  }
  return "";
}

class BenchmarkDir : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("benchmark_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  // The benchmark executable with these arguments: exit code, stdout and stderr in *output.
  static int benchmark(const std::vector<std::string>& args, std::string* output) {
    return b::runCapture(SWARM_BENCHMARK_EXE, args, output);
  }
  static std::string read(const std::string& file) {
    std::ifstream in(file);
    std::stringstream text;
    text << in.rdbuf();
    return text.str();
  }
  // The rows of a CSV file as fields: a quoted field may hold commas and "" (a refusal's message does).
  static std::vector<std::vector<std::string>> rows(const std::string& file) {
    std::vector<std::vector<std::string>> all;
    std::istringstream in(read(file));
    for (std::string line; std::getline(in, line);) {
      std::vector<std::string> fields(1);
      bool quoted = false;
      for (std::size_t i = 0; i < line.size(); ++i) {
        const char c = line[i];
        if (quoted && c == '"' && i + 1 < line.size() && line[i + 1] == '"') fields.back() += '"', ++i;
        else if (c == '"') quoted = !quoted;
        else if (c == ',' && !quoted) fields.emplace_back();
        else fields.back() += c;
      }
      all.push_back(fields);
    }
    return all;
  }
  static std::size_t column(const std::vector<std::string>& header, const std::string& name) {
    const auto it = std::find(header.begin(), header.end(), name);
    EXPECT_NE(it, header.end()) << "no column " << name;
    return static_cast<std::size_t>(it - header.begin());
  }
  // A finished run as the pool leaves it.
  void writeRun(const std::string& name, double hellinger, const std::string& settling, const std::string& effort,
                const std::string& contacts) {
    const fs::path run = dir_ / name;
    fs::create_directories(run);
    std::ofstream(run / "exit_code.txt") << "0\n";
    std::ofstream(run / "summary.json")
        << "{\"interrupted\": false, \"l2_error_initial\": 3, \"l2_error_final\": 1,\n"
           " \"wall_seconds\": 0.5, \"parameters\": {\"robots\": 8},\n"
           " \"evaluation\": {\"hellinger_final\": "
        << hellinger << ", \"total_variation_final\": 0.05, \"l2_error_reference_final\": " << 10 * hellinger
        << ", \"settling_metric\": \"hellinger\", \"settling_epsilon\": 0.2, \"settling_time_s\": " << settling << "}"
        << effort << "}\n";
    std::ofstream(run / "metrics.csv") << "t,l2_error,contacts,max_overlap,limited_fraction,hellinger\n"
                                          "0,3,"
                                       << contacts << ",0.001,0,0.9\n0.5,2,4,0.002,0,"
                                       << hellinger + 0.2 << "\n1,1,8,0.0005,0," << hellinger << "\n";
  }
  fs::path dir_;
};

}  // namespace

TEST(BenchmarkArguments, LawsAreControllersWithAnOptionalEstimator) {
  const auto laws = b::parseBenchmarkLaws("feedback, feedback-local : consensus ,none", "--laws");
  ASSERT_EQ(laws.size(), 3u);
  EXPECT_EQ(laws[0].controller, "feedback");
  EXPECT_EQ(laws[0].estimator, "");
  EXPECT_EQ(laws[1].name, "feedback-local:consensus");
  EXPECT_EQ(laws[1].controller, "feedback-local");
  EXPECT_EQ(laws[1].estimator, "consensus");
  EXPECT_NE(lawError("").find("--laws: an empty name"), std::string::npos);
  EXPECT_NE(lawError("feedback,,none").find("an empty name"), std::string::npos);
  EXPECT_NE(lawError("a:b:c").find("one ':' at most"), std::string::npos);
  EXPECT_NE(lawError("feedback:").find("no estimator after ':'"), std::string::npos);
  EXPECT_NE(lawError(":kde").find("no controller before ':'"), std::string::npos);
  EXPECT_NE(lawError("feedback,feedback").find("'feedback' is listed twice"), std::string::npos);
  EXPECT_NE(lawError("a:kde,a : kde").find("'a:kde' is listed twice"), std::string::npos);
  // The same controller on two estimators is two laws.
  EXPECT_EQ(lawError("feedback-local:consensus,feedback-local:local-kde"), "");
}

TEST(BenchmarkArguments, AnAxisIsOneParameterAndItsValues) {
  const auto axis = b::parseBenchmarkAxis("robots=128, 256,512", "--axis");
  EXPECT_EQ(axis.name, "robots");
  EXPECT_EQ(axis.values, (std::vector<std::string>{"128", "256", "512"}));
  EXPECT_NE(axisError("robots").find("expected NAME=V1,V2"), std::string::npos);
  EXPECT_NE(axisError("=1,2").find("no parameter name"), std::string::npos);
  EXPECT_NE(axisError("robots=").find("--axis robots: an empty name"), std::string::npos);
  EXPECT_NE(axisError("robots=1,1").find("'1' is listed twice"), std::string::npos);
}

// Median and range by hand; a missing value is left out, a never-settled one sorts last.
TEST(BenchmarkStatistics, MedianAndRangeOverTheSeeds) {
  const double nan = std::nan("");
  auto s = b::seedSpread({3, 1, 2});
  EXPECT_EQ(s.median, 2);
  EXPECT_EQ(s.min, 1);
  EXPECT_EQ(s.max, 3);
  EXPECT_EQ(s.values, 3);
  EXPECT_EQ(b::seedSpread({4, 1, 3, 2}).median, 2.5);
  s = b::seedSpread({nan, 1, 3});
  EXPECT_EQ(s.median, 2);
  EXPECT_EQ(s.missing, 1);
  EXPECT_EQ(s.values, 2);
  s = b::seedSpread({kInf, 2, 5});
  EXPECT_EQ(s.median, 5);
  EXPECT_EQ(s.min, 2);
  EXPECT_EQ(s.max, kInf);
  EXPECT_EQ(s.infinite, 1);
  EXPECT_EQ(b::seedSpread({kInf, 2}).median, kInf);  // half never settled: the median did not
  EXPECT_EQ(b::seedSpread({kInf, kInf, 2}).median, kInf);
  s = b::seedSpread({nan, nan});
  EXPECT_TRUE(std::isnan(s.median));
  EXPECT_EQ(s.values, 0);
  EXPECT_EQ(s.missing, 2);
  EXPECT_TRUE(std::isnan(b::seedSpread({}).median));
}

// Three seeds written by hand: the cell's numbers are the median and range of theirs, a run that
// never settled and a run without effort are counted as such, the curve is the median per sample.
TEST_F(BenchmarkDir, ACellsStatisticsAreTheSeedsOwn) {
  const std::string effort = ", \"effort\": {\"path_length_mean_m\": 0.4, \"integrated_speed_squared_mean_m2_per_s\": 0.02}";
  writeRun("s1", 0.3, "4", effort, "0");
  writeRun("s2", 0.1, "null", effort, "0");
  writeRun("s3", 0.2, "2", "", "0");  // no effort object: missing, not 0
  std::vector<b::BenchmarkRunResult> results;
  for (const char* name : {"s1", "s2", "s3"}) results.push_back(b::readBenchmarkRun(path(name)));
  EXPECT_EQ(results[0].status, "ok");
  EXPECT_EQ(results[1].settling_time_s, kInf);
  EXPECT_TRUE(std::isnan(results[2].path_length_m));
  EXPECT_DOUBLE_EQ(results[0].contacts_per_robot_s, 4.0 / 8.0);  // mean of 0, 4, 8 contacts over N = 8
  EXPECT_DOUBLE_EQ(results[0].max_overlap_m, 0.002);
  b::BenchmarkCell cell;
  cell.law = b::parseBenchmarkLaws("feedback", "--laws")[0];
  cell.plant = "ideal";
  cell.knowledge = "central estimate";
  const auto stats = b::aggregateBenchmarkCell(cell, {&results[0], &results[1], &results[2]}, 3);
  EXPECT_EQ(stats.status, "ok");
  EXPECT_EQ(stats.ok, 3);
  EXPECT_DOUBLE_EQ(stats.hellinger.median, 0.2);
  EXPECT_DOUBLE_EQ(stats.hellinger.min, 0.1);
  EXPECT_DOUBLE_EQ(stats.hellinger.max, 0.3);
  EXPECT_DOUBLE_EQ(stats.l2_reference.median, 2.0);
  EXPECT_DOUBLE_EQ(stats.settling.median, 4.0);  // {2, 4, never}
  EXPECT_DOUBLE_EQ(stats.settling.min, 2.0);
  EXPECT_EQ(stats.settling.max, kInf);
  EXPECT_EQ(stats.settling.infinite, 1);
  EXPECT_DOUBLE_EQ(stats.effort.median, 0.02);
  EXPECT_EQ(stats.effort.values, 2);
  EXPECT_EQ(stats.effort.missing, 1);
  ASSERT_EQ(stats.t.size(), 3u);
  EXPECT_DOUBLE_EQ(stats.median[1], 0.4);  // 0.5, 0.3, 0.4 at t = 0.5
  EXPECT_DOUBLE_EQ(stats.low[1], 0.3);
  EXPECT_DOUBLE_EQ(stats.high[2], 0.3);
  EXPECT_EQ(stats.settling_metric, "hellinger");

  b::BenchmarkSetup setup;
  setup.scenario = "transport";
  setup.robots = 8;
  setup.duration_s = 1;
  setup.seeds = 3;
  setup.plants = {"ideal"};
  setup.settling_metric = "hellinger";
  setup.settling_epsilon = 0.2;
  const std::string md = b::benchmarkReportMarkdown({cell}, {stats}, setup);
  EXPECT_NE(md.find("| 1 | feedback | central estimate | 3/3 | 0.2 (0.1–0.3) | 2 (1–3) | 4 (2–never), not settled in 1/3 |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| 0.02, missing in 1/3 |"), std::string::npos) << md;  // equal seeds: no range
  const std::string csv = b::benchmarkReportCsv({cell}, {stats}, setup);
  EXPECT_NE(csv.find("\nfeedback,feedback,,ideal,,,central estimate,ok,,3,3,0.2,0.1,0.3,0,"), std::string::npos) << csv;
  EXPECT_NE(csv.find(",4,2,inf,0,"), std::string::npos) << csv;  // settling median, min, max, missing
  EXPECT_NE(csv.find(",1,hellinger,0.2\n"), std::string::npos) << csv;  // one seed not settled
}

// A run that exited on bad input is the scenario refusing the cell, with its message.
TEST_F(BenchmarkDir, ARunRefusedAtItsStartIsARefusedCell) {
  fs::create_directories(dir_ / "r1");
  std::ofstream(dir_ / "r1" / "exit_code.txt") << "2\n";
  std::ofstream(dir_ / "r1" / "log.txt") << "transport: error: controller 'x' steers by the robots' headings\n";
  const auto r = b::readBenchmarkRun(path("r1"));
  EXPECT_EQ(r.status, "refused");
  EXPECT_EQ(r.refusal, "controller 'x' steers by the robots' headings");
  b::BenchmarkCell cell;
  cell.law = b::parseBenchmarkLaws("x", "--laws")[0];
  const auto stats = b::aggregateBenchmarkCell(cell, {&r}, 1);
  EXPECT_EQ(stats.status, "refused");
  EXPECT_EQ(stats.reason, r.refusal);
  // Any other failure is a failure.
  std::ofstream(dir_ / "r1" / "exit_code.txt") << "1\n";
  EXPECT_EQ(b::readBenchmarkRun(path("r1")).status, "failed");
}

// Bad input: exit 2 naming the flag and the value, nothing written.
TEST_F(BenchmarkDir, BadInputIsNamedAndWritesNothing) {
  const std::string out = path("out");
  const struct {
    std::vector<std::string> args;
    std::string message;
  } cases[] = {
      {{"--laws", "feedbak"}, "--laws: unknown controller 'feedbak' of transport (did you mean 'feedback'?)"},
      {{"--laws", "feedback-local:consensos"}, "unknown estimator 'consensos' of transport (did you mean 'consensus'?)"},
      {{"--plants", "ideal,box2"}, "--plants: unknown plant 'box2' of transport (did you mean 'box2d'?)"},
      {{"--axis", "robot=32,64"}, "--axis = 'robot=32,64': unknown parameter 'robot' (did you mean 'robots'?)"},
      {{"--axis", "controller=none"}, "controller is an axis of the benchmark already"},
      {{"--axis", "sigma=0.001,-1"}, "--axis sigma = '-1' is rejected by transport"},
      {{"--set", "duration=1"}, "set by the benchmark (use --duration)"},
      {{"--seeds", "0"}, "--seeds = '0'"},
      {{"--duration", "-2"}, "--duration = '-2'"},
      {{"--n-sweep", "--axis", "sigma=0.001"}, "--n-sweep is an axis of its own"},
      {{"--laws", "feedback-local", "--plants", "ideal"}, "refuses every cell asked for: controller 'feedback-local'"},
  };
  for (const auto& c : cases) {
    std::vector<std::string> args = c.args;
    args.insert(args.end(), {"--out", out, "--set", "robots=16"});
    std::string output;
    EXPECT_EQ(benchmark(args, &output), 2) << output;
    EXPECT_NE(output.find(c.message), std::string::npos) << output;
    EXPECT_FALSE(fs::exists(out)) << c.args[0];
  }
}

// A tiny benchmark end to end: two laws run on two plants, a third is refused on both (it needs
// each robot's own estimate, which the scenario's kde does not make) and reported so; the report's
// numbers are the runs' own; a restart runs nothing.
TEST_F(BenchmarkDir, ATinyBenchmarkWritesItsReportAndReportsARefusedCell) {
  const std::string out = path("out");
  const std::vector<std::string> args = {"--laws", "feedback,none,feedback-local", "--plants", "ideal,box2d",
                                         "--seeds", "2", "--duration", "0.4", "--set", "robots=48", "--out", out};
  std::string output;
  ASSERT_EQ(benchmark(args, &output), 0) << output;
  EXPECT_NE(output.find("8 runs: 8 ran"), std::string::npos) << output;
  EXPECT_NE(output.find("feedback-local on ideal is refused"), std::string::npos) << output;
  for (const char* file : {"report.md", "report.csv", "runs.csv", "errors.png", "errors.svg", "accuracy_vs_effort.png",
                           "accuracy_vs_effort.svg", "run.json"})
    EXPECT_TRUE(fs::exists(fs::path(out) / file)) << file;
  EXPECT_FALSE(fs::exists(fs::path(out) / "settling_vs_n.png"));  // no N axis

  const auto report = rows(out + "/report.csv");
  ASSERT_EQ(report.size(), 7u);  // header + 3 laws x 2 plants
  const auto& h = report[0];
  int refused = 0;
  for (std::size_t i = 1; i < report.size(); ++i) {
    const auto& row = report[i];
    ASSERT_EQ(row.size(), h.size()) << i;
    if (row[column(h, "law")] == "feedback-local") {
      ++refused;
      EXPECT_EQ(row[column(h, "status")], "refused");
      EXPECT_NE(row[column(h, "reason")].find("does not make"), std::string::npos) << row[column(h, "reason")];
      EXPECT_EQ(row[column(h, "seeds_ok")], "0");
    } else {
      EXPECT_EQ(row[column(h, "status")], "ok");
      EXPECT_EQ(row[column(h, "seeds_ok")], "2");
      EXPECT_EQ(row[column(h, "knowledge")], row[column(h, "law")] == "none" ? "nothing" : "central estimate");
      EXPECT_EQ(row[column(h, "effort_m2_per_s_median")] == "", row[column(h, "effort_m2_per_s_missing")] == "2");
    }
  }
  EXPECT_EQ(refused, 2);
  // Every ran cell's median and range are those of its rows in runs.csv (two seeds: the median is
  // their mean), and those rows are the runs' own summary.json.
  const auto runs = rows(out + "/runs.csv");
  ASSERT_EQ(runs.size(), 9u);  // header + 2 laws x 2 plants x 2 seeds
  const auto& rh = runs[0];
  int compared = 0;
  for (std::size_t i = 1; i < report.size(); ++i) {
    const auto& row = report[i];
    if (row[column(h, "status")] != "ok") continue;
    std::vector<double> finals;
    for (std::size_t j = 1; j < runs.size(); ++j)
      if (runs[j][column(rh, "law")] == row[column(h, "law")] && runs[j][column(rh, "plant")] == row[column(h, "plant")]) {
        finals.push_back(std::stod(runs[j][column(rh, "hellinger_final")]));
        const auto own = b::readBenchmarkRun(out + "/runs/" + runs[j][column(rh, "run")]);
        EXPECT_EQ(own.hellinger_final, finals.back()) << runs[j][0];
      }
    ASSERT_EQ(finals.size(), 2u) << row[0] << " " << row[3];
    EXPECT_DOUBLE_EQ(std::stod(row[column(h, "hellinger_final_median")]), 0.5 * (finals[0] + finals[1]));
    EXPECT_DOUBLE_EQ(std::stod(row[column(h, "hellinger_final_min")]), std::min(finals[0], finals[1]));
    EXPECT_DOUBLE_EQ(std::stod(row[column(h, "hellinger_final_max")]), std::max(finals[0], finals[1]));
    ++compared;
  }
  EXPECT_EQ(compared, 4);
  const std::string md = read(out + "/report.md");
  EXPECT_NE(md.find("## Plant `box2d`"), std::string::npos);
  EXPECT_NE(md.find("## Refused cells"), std::string::npos);
  EXPECT_NE(md.find("| feedback-local | ideal, box2d | controller 'feedback-local' uses each robot's own estimate"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("`settling_vs_n` is drawn where the axis is the robot count"), std::string::npos);

  ASSERT_EQ(benchmark(args, &output), 0) << output;
  EXPECT_NE(output.find("0 ran, 8 already done"), std::string::npos) << output;
}

// An N axis draws settling time against N; a law on an estimator of its own runs on it.
TEST_F(BenchmarkDir, AnNAxisDrawsSettlingTimeAgainstN) {
  const std::string out = path("out");
  std::string output;
  ASSERT_EQ(benchmark({"--laws", "feedback-local:consensus,psg-imc:consensus,psg-imc", "--plants", "ideal", "--seeds", "1",
                       "--duration", "0.2",
                       "--axis", "robots=24,48", "--out", out},
                      &output),
            0)
      << output;
  EXPECT_TRUE(fs::exists(fs::path(out) / "settling_vs_n.png"));
  EXPECT_TRUE(fs::exists(fs::path(out) / "settling_vs_n.svg"));
  const auto report = rows(out + "/report.csv");
  ASSERT_EQ(report.size(), 7u);  // 3 laws x 2 N
  const auto& h = report[0];
  EXPECT_EQ(report[1][column(h, "axis")], "robots");
  EXPECT_EQ(report[1][column(h, "axis_value")], "24");
  EXPECT_EQ(report[4][column(h, "axis_value")], "48");
  EXPECT_EQ(report[1][column(h, "estimator")], "consensus");
  // What the robots must know depends on the estimator for a law that reads its own estimate where
  // there is one: psg-imc's histogram is the supervisor's count on kde, each robot's own on consensus.
  EXPECT_EQ(report[1][column(h, "knowledge")], "own estimate from neighbours");
  EXPECT_EQ(report[2][column(h, "law")], "psg-imc:consensus");
  EXPECT_EQ(report[2][column(h, "knowledge")], "own estimate from neighbours");
  EXPECT_EQ(report[3][column(h, "law")], "psg-imc");
  EXPECT_EQ(report[3][column(h, "knowledge")], "every position (supervisor)");
  EXPECT_TRUE(fs::exists(fs::path(out) / "runs" / "controller=feedback-local_estimator=consensus_plant=ideal_robots=24_seed=1"));
}

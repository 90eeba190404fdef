#include <swarm/common/types.hpp>
#include <swarm/render/line_plot.hpp>
#include <swarm/scenario/batch.hpp>
#include <swarm/scenario/run_directory.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

namespace b = swarm::scenario::batch;
namespace sc = swarm::scenario;

namespace {

std::string errorOf(const std::string& text) {
  try {
    b::parseGridText(text, "g.toml");
  } catch (const swarm::InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(BatchGrid, ExpandsEveryCombinationTimesSeedsSortedByName) {
  const auto grid = b::parseGridText(
      "scenario = \"transport\"\nseeds = [2, 1]\n[fixed]\nrobots = 64\n[grid]\nradius = [0.005, 0.01]\n"
      "alpha = [0.03, 0.06, 0.1]\n",
      "g.toml");
  const auto runs = b::expandGrid(grid);
  ASSERT_EQ(runs.size(), 12u);
  EXPECT_EQ(runs.front().name, "alpha=0.03_radius=0.005_seed=1");
  EXPECT_EQ(runs.back().name, "alpha=0.1_radius=0.01_seed=2");
  for (std::size_t i = 1; i < runs.size(); ++i) EXPECT_LT(runs[i - 1].name, runs[i].name);
  ASSERT_EQ(runs[0].fixed.size(), 1u);
  EXPECT_EQ(runs[0].fixed[0], (b::Assignment{"robots", "64"}));
  const auto args = b::runArguments(runs[0], "D");
  const std::vector<std::string> want = {"--quiet", "--out", "D", "--set", "robots=64", "--set", "alpha=0.03",
                                         "--set", "radius=0.005", "--set", "seed=1"};
  EXPECT_EQ(args, want);
}

TEST(BatchGrid, DefaultSeedIsOneAndStringsAndBoolsPassThrough) {
  const auto runs = b::expandGrid(b::parseGridText(
      "scenario = \"transport\"\n[grid]\nphysics = [\"ideal\", \"box2d\"]\ntarget = [\"image:a b/c.png\"]\n", "g.toml"));
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_EQ(runs[0].seed, 1u);
  EXPECT_EQ(runs[0].name, "physics=box2d_target=image_a_b_c.png_seed=1");
}

TEST(BatchNames, SanitisedForTheFilesystemAndUnique) {
  EXPECT_EQ(b::sanitiseName("a/b c"), "a_b_c");
  EXPECT_EQ(b::sanitiseName("../x"), "__x");
  EXPECT_EQ(b::sanitiseName(".hidden"), "_.hidden");
  EXPECT_EQ(b::runDirectoryName({{"max-speed", "inf"}}, 3), "max_speed=inf_seed=3");
  EXPECT_LE(b::runDirectoryName({{"target", std::string(500, 'x')}}, 1).size(), 200u);
  std::vector<b::RunSpec> runs(3);
  runs[0].name = runs[1].name = "a";
  runs[2].name = "a_2";
  b::makeNamesUnique(runs);
  EXPECT_EQ(runs[0].name, "a");
  EXPECT_EQ(runs[1].name, "a_3");
  EXPECT_EQ(runs[2].name, "a_2");
  EXPECT_EQ(b::formatNumber(0.0005), "0.0005");
  EXPECT_EQ(b::formatNumber(0.1 + 0.2), "0.30000000000000004");
}

TEST(BatchGrid, ValidationErrorsNameTheFileKeyAndSuggestion) {
  EXPECT_NE(errorOf("scenario = \"transport\"\n[grid]\nalpah = [1]\n").find("g.toml': [grid]: unknown parameter 'alpah' (did you mean 'alpha'?)"),
            std::string::npos);
  EXPECT_NE(errorOf("scenario = \"transport\"\n[fixed]\nbandwith = 1\n[grid]\nalpha=[1]\n").find("did you mean 'bandwidth'"),
            std::string::npos);
  EXPECT_NE(errorOf("scenario = \"transport\"\n[grid]\nalpha = []\n").find("'alpha': the list is empty"), std::string::npos);
  EXPECT_NE(errorOf("scenario = \"transport\"\n[grid]\nalpha = 0.1\n").find("expected a list"), std::string::npos);
  EXPECT_NE(errorOf("scenario = \"transport\"\n[grid]\nalpha = [-1]\n").find("alpha = '-1'"), std::string::npos);
  EXPECT_NE(errorOf("scenario = \"transport\"\nseeds = []\n[grid]\nalpha = [1]\n").find("'seeds': the list is empty"),
            std::string::npos);
  EXPECT_NE(errorOf("scenario = \"transport\"\n[grid]\nseed = [1]\n").find("seeds = [...]"), std::string::npos);
  EXPECT_NE(errorOf("[grid]\nalpha = [1]\n").find("missing 'scenario"), std::string::npos);
  EXPECT_NE(errorOf("scenario = \"transport\"\n").find("missing the [grid]"), std::string::npos);
  EXPECT_NE(errorOf("scenario = \"transport\"\nalpha = 1\n[grid]\nradius=[0.01]\n").find("go in [fixed] or [grid]"),
            std::string::npos);
  EXPECT_NE(errorOf("scenario = \"transport\"\n[fixed]\nalpha = 1\n[grid]\nalpha=[0.1]\n").find("also given"),
            std::string::npos);
  // A path names a program of one's own (found when the sweep starts); "." and ".." name none.
  EXPECT_EQ(errorOf("scenario = \"../my_transport\"\n[grid]\nalpha=[0.1]\n"), "");
  EXPECT_NE(errorOf("scenario = \"..\"\n[grid]\nalpha=[0.1]\n").find("must name an executable"), std::string::npos);
  EXPECT_NE(errorOf("scenario = \"transport\"\n[grid\n").find("line 2"), std::string::npos);
  EXPECT_EQ(errorOf("scenario = \"transport\"\n[grid]\nalpha = [0.1]\n"), "");
}

TEST(BatchSummary, ParsesTheFiguresAndRejectsTruncatedFiles) {
  const std::string json =
      "{\n  \"scenario\": \"transport\",\n  \"interrupted\": false,\n  \"l2_error_initial\": 1.5,\n"
      "  \"l2_error_final\": 0.25,\n  \"wall_seconds\": 2e-1,\n  \"realtime_factor\": 12,\n"
      "  \"version\": \"0.1.0\",\n  \"git_commit\": \"abc123\",\n  \"packing\": {\"required_area_fraction\": 2.44, \"capped\": true},\n"
      "  \"profile\": {\"kde\": 0.1, \"total\": 0.2},\n  \"warnings\": [\"a \\\"quoted\\\" b\"],\n"
      "  \"parameters\": {\"alpha\": 0.03, \"nested\": {\"x\": [1, 2, {}]}}\n}\n";
  const auto s = b::parseSummary(json);
  ASSERT_TRUE(s.has_value());
  EXPECT_FALSE(s->interrupted);
  EXPECT_DOUBLE_EQ(s->l2_error_initial, 1.5);
  EXPECT_DOUBLE_EQ(s->l2_error_final, 0.25);
  EXPECT_DOUBLE_EQ(s->wall_seconds, 0.2);
  EXPECT_DOUBLE_EQ(s->realtime_factor, 12);
  EXPECT_DOUBLE_EQ(s->required_area_fraction, 2.44);
  EXPECT_TRUE(s->capped);
  EXPECT_EQ(s->version, "0.1.0 (git abc123)");
  EXPECT_FALSE(b::parseSummary(json.substr(0, json.size() / 2)).has_value());
  EXPECT_FALSE(b::parseSummary("{\"l2_error_initial\": 1, \"l2_error_final\": 1}").has_value());  // no interrupted
  const auto interrupted = b::parseSummary("{\"interrupted\": true, \"l2_error_initial\": 1, \"l2_error_final\": null}");
  ASSERT_TRUE(interrupted.has_value());
  EXPECT_TRUE(interrupted->interrupted);
  EXPECT_TRUE(std::isnan(interrupted->l2_error_final));
  EXPECT_FALSE(interrupted->capped);  // no packing object
  EXPECT_FALSE(b::parseSummary("").has_value());
}

TEST(BatchMetrics, PlateauAndTimeToTwiceThePlateau) {
  // 10 rows: the last 20% are rows 8 and 9 (0.1 and 0.3) -> plateau 0.2; 2x = 0.4 first reached at t = 0.6.
  std::string csv = "t,l2_error,contacts,max_overlap,limited_fraction\n";
  const double l2[] = {2.0, 1.6, 1.2, 1.0, 0.8, 0.5, 0.4, 0.3, 0.1, 0.3};
  for (int i = 0; i < 10; ++i)
    csv += std::to_string(i * 0.1) + "," + std::to_string(l2[i]) + "," + std::to_string(i) + ",0.001,0.5\n";
  csv += "1.0,0.2";  // a partly flushed last line (interrupted run) is dropped
  const auto m = b::parseMetrics(csv);
  ASSERT_EQ(m.rows(), 10u);
  const double p = b::plateau(m.column("l2_error"));
  EXPECT_NEAR(p, 0.2, 1e-12);
  EXPECT_NEAR(b::timeToWithin(m.column("t"), m.column("l2_error"), 2.0, p), 0.6, 1e-12);
  EXPECT_TRUE(std::isnan(b::timeToWithin(m.column("t"), m.column("l2_error"), 0.1, p)));
  EXPECT_NEAR(b::plateau({5.0}), 5.0, 1e-12);
  EXPECT_NEAR(b::plateau({1, 1, 1, 1, 1, 1, 4}), 2.5, 1e-12);  // ceil(0.2 * 7) = 2 rows
  EXPECT_THROW(b::parseMetrics("t,l2_error\n0,1\nx,2\n0.2,1\n"), std::runtime_error);
  const auto [mean, sd] = b::meanStd({1, 2, 3, std::nan("")});
  EXPECT_DOUBLE_EQ(mean, 2);
  EXPECT_DOUBLE_EQ(sd, 1);
  EXPECT_DOUBLE_EQ(b::meanStd({4}).second, 0);
}

TEST(BatchRuns, CompletenessAndFiguresFromADirectory) {
  const auto dir = std::filesystem::temp_directory_path() / ("batch_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::vector<std::string> args = {"--quiet", "--set", "alpha=0.1"};
  EXPECT_FALSE(b::runIsComplete(dir.string(), args));
  std::ofstream(dir / "summary.json") << "{\"interrupted\": false, \"l2_error_initial\": 2, \"l2_error_final\": 0.5}";
  std::ofstream(dir / "metrics.csv") << "t,l2_error,mass,mean_speed,max_speed,mean_target_speed,limited_fraction,contacts,max_overlap\n"
                                        "0,2,1,0,0,0,0.5,4,0.001\n0.1,1,1,0,0,0,0.25,2,0.003\n";
  // Issue 17: only the run's own record (run.json, complete, these arguments) makes it finished;
  // a summary beside no run.json may be an earlier run's.
  EXPECT_FALSE(b::runIsComplete(dir.string(), args));
  sc::RunManifest(dir.string(), "transport", {"--quiet", "--set", "alpha=0.2"}, {}).finish(sc::RunState::Complete, 0);
  EXPECT_FALSE(b::runIsComplete(dir.string(), args));  // made with other parameters: rerun
  sc::RunManifest(dir.string(), "transport", args, {}).finish(sc::RunState::Failed, 1);
  EXPECT_FALSE(b::runIsComplete(dir.string(), args));  // these parameters, but it failed
  sc::RunManifest(dir.string(), "transport", args, {}).finish(sc::RunState::Complete, 0);
  EXPECT_TRUE(b::runIsComplete(dir.string(), args));
  const auto f = b::readRunFigures(dir.string());
  EXPECT_EQ(f.status, "ok");
  EXPECT_DOUBLE_EQ(f.plateau, 1.0);
  EXPECT_DOUBLE_EQ(f.mean_contacts, 3.0);
  EXPECT_DOUBLE_EQ(f.max_overlap, 0.003);
  EXPECT_DOUBLE_EQ(f.mean_limited_fraction, 0.375);
  std::ofstream(dir / "summary.json") << "{\"interrupted\": true, \"l2_error_initial\": 2, \"l2_error_final\": 0.5}";
  EXPECT_FALSE(b::runIsComplete(dir.string(), args));
  EXPECT_EQ(b::readRunFigures(dir.string()).status, "interrupted");
  EXPECT_EQ(b::readRunFigures(dir.string()).problem, "");
  // A metrics.csv that gives no figures says why (it used to be swallowed).
  std::ofstream(dir / "metrics.csv") << "t,l2_error\n0,2\n";
  EXPECT_EQ(b::readRunFigures(dir.string()).problem, "metrics.csv has no column 'contacts'");
  std::ofstream(dir / "metrics.csv") << "t,l2_error\n0,2\n0.1,x\n0.2,1\n";
  EXPECT_NE(b::readRunFigures(dir.string()).problem.find("row 3 is malformed"), std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(BatchTables, SweepCsvHasOneRowPerRunWithItsParameters) {
  auto runs = b::expandGrid(b::parseGridText("scenario=\"transport\"\nseeds=[1]\n[grid]\nalpha=[0.1,0.2]\n", "g"));
  std::vector<b::RunFigures> figures(2);
  figures[0].status = "ok";
  figures[0].summary.l2_error_final = 0.5;
  figures[1].status = "failed";
  figures[1].exit_code = 1;
  const std::string csv = b::sweepCsv(runs, figures);
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "name,alpha,seed,status,exit_code,l2_error_initial,l2_error_final,plateau,time_to_2x_plateau,wall_seconds,"
            "realtime_factor,mean_contacts,max_overlap,mean_limited_fraction");
  EXPECT_NE(csv.find("\nalpha=0.1_seed=1,0.1,1,ok,,0,0.5,"), std::string::npos);
  EXPECT_NE(csv.find("\nalpha=0.2_seed=1,0.2,1,failed,1,,,"), std::string::npos);
  EXPECT_EQ(b::csvField("a,b"), "\"a,b\"");
}

TEST(LinePlot, DrawsCurvesBandsAndRejectsMismatchedSeries) {
  swarm::render::PlotSeries s;
  s.label = "a";
  s.x = {0, 1, 2};
  s.y = {1, 0.1, 0.01};
  s.y_low = {0.5, 0.05, 0.005};
  s.y_high = {2, 0.2, 0.02};
  swarm::render::LinePlotOptions o;
  o.width_px = 400;
  o.height_px = 300;
  const auto img = swarm::render::drawLinePlot({s}, o);
  ASSERT_EQ(img.width, 400);
  std::size_t coloured = 0;
  for (std::size_t i = 0; i + 2 < img.rgb.size(); i += 3)
    if (img.rgb[i + 2] > img.rgb[i] + 60) ++coloured;  // the first palette colour is blue
  EXPECT_GT(coloured, 200u);
  s.y.pop_back();
  EXPECT_THROW(swarm::render::drawLinePlot({s}, o), swarm::InputError);
}

// Parts are swept like any parameter; a program's own parts and parameters come from its catalog
// (--list-parameters), and without it they are unknown.
TEST(BatchGrid, PartsAreSweptAndAProgramsOwnPartsComeFromItsCatalog) {
  const auto runs = b::expandGrid(
      b::parseGridText("scenario = \"transport\"\n[grid]\ncontroller = [\"feedback\", \"feedback-repulsion\"]\n", "g.toml"));
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_EQ(runs[0].name, "controller=feedback-repulsion_seed=1");
  const std::string own = "scenario = \"mine\"\n[grid]\ncontroller = [\"my-law\"]\nmy-gain = [0.1]\n";
  EXPECT_NE(errorOf(own).find("unknown"), std::string::npos);
  const b::ScenarioCatalog catalog =
      b::ScenarioCatalog::parse("parameter controller\nparameter my-gain\nalias my_gain my-gain\npart controller my-law\n");
  EXPECT_EQ(b::expandGrid(b::parseGridText(own, "g.toml", &catalog)).size(), 1u);
  EXPECT_THROW(b::parseGridText("scenario = \"mine\"\n[fixed]\nmy-gain = 1\n[grid]\nmy_gain = [2]\n", "g.toml", &catalog),
               swarm::InputError);  // one parameter twice, under its two spellings
  EXPECT_THROW(b::ScenarioCatalog::parse("bogus line\n"), std::runtime_error);
}

// Issue 25: a sweep's resume depended on how --out was spelled (a trailing slash, an absolute path,
// another working directory reran every finished run). One spelling for all, also for what a run
// recorded before.
TEST(BatchRuns, TheOutputDirectoryHasOneSpellingAndResumeFindsItsRuns) {
  namespace fs = std::filesystem;
  const fs::path base = fs::temp_directory_path() / ("batch_spelling_" + std::to_string(::getpid()));
  fs::create_directories(base / "sub");
  const fs::path previous = fs::current_path();
  fs::current_path(base);
  const std::string absolute = fs::weakly_canonical(base / "d").string();
  for (const std::string& spelling : std::vector<std::string>{"d", "d/", "./d", "d//", "sub/../d", absolute, absolute + "/"})
    EXPECT_EQ(b::normaliseOutputDirectory(spelling), absolute) << spelling;
  fs::create_directories(base / "d" / "runs" / "r");
  const std::string run_dir = (base / "d" / "runs" / "r").string();
  const auto args = [](const std::string& out) {
    return std::vector<std::string>{"--quiet", "--out", out + "/runs/r", "--set", "seed=1"};
  };
  std::ofstream(base / "d" / "runs" / "r" / "summary.json")
      << "{\"interrupted\": false, \"l2_error_initial\": 1, \"l2_error_final\": 0.5}";
  // A run an earlier sweep recorded with a relative --out, resumed from the same working directory.
  sc::RunManifest(run_dir, "transport", args("d"), {}).finish(sc::RunState::Complete, 0);
  for (const std::string& spelling : std::vector<std::string>{"d", "d/", absolute})
    EXPECT_TRUE(b::runIsComplete(run_dir, args(b::normaliseOutputDirectory(spelling)))) << spelling;
  // A run recorded as sweeps now record it (normalised), resumed from another working directory.
  sc::RunManifest(run_dir, "transport", args(absolute), {}).finish(sc::RunState::Complete, 0);
  fs::current_path(base / "sub");
  EXPECT_TRUE(b::runIsComplete(run_dir, args(b::normaliseOutputDirectory("../d"))));
  EXPECT_FALSE(b::runIsComplete(run_dir, args(b::normaliseOutputDirectory("d"))));  // sub/d is another place
  fs::current_path(previous);
  fs::remove_all(base);
}

// Issue 25: a program a batch cannot read back (crowding: two runs and a comparison, no summary of
// its own) says so in its catalog, and one that lists nothing is no scenario.
TEST(BatchGrid, ACatalogSaysWhenTheProgramCannotBeBatched) {
  const b::ScenarioCatalog crowding = b::ScenarioCatalog::parse("parameter robots\nnot-batchable two runs per directory\n");
  EXPECT_EQ(crowding.not_batchable, "two runs per directory");
  EXPECT_EQ(b::ScenarioCatalog::parse("parameter robots\n").not_batchable, "");
  EXPECT_THROW(b::ScenarioCatalog::parse(""), std::runtime_error);  // /bin/true lists nothing
}

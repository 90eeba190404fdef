// The benchmark: density-control laws x plants x seeds (x one more axis) of one scenario, on the job
// pool, ranked on law-independent metrics (docs/benchmark.md). A user's laws take part by name
// through their own program: benchmark --scenario ./my_transport --laws feedback,swirl (its
// --list-parameters answers for its parts, as for robustness and distributed).
#pragma once

#include <swarm/render/line_plot.hpp>
#include <swarm/scenario/batch.hpp>

#include <array>
#include <limits>
#include <string>
#include <vector>

namespace swarm::scenario::batch {

// The laws of a default benchmark: those of these the scenario has registered (the others are left
// out with a note, so that one list serves builds with and without them).
inline constexpr std::array<const char*, 5> kBenchmarkLaws = {"feedback", "markov", "psg-imc", "assignment",
                                                               "field-diffusion"};
inline constexpr std::array<const char*, 4> kBenchmarkPlants = {"ideal", "box2d", "diff-drive", "double-integrator"};

// The size of a default and a --quick benchmark (each is timed in docs/benchmark.md).
struct BenchmarkPreset {
  int robots = 0;
  double duration_s = 0;
  int seeds = 0;
};
// The default is the paper's N = 1,024 on the transport scenario; --quick halves N (the Hellinger
// floor sqrt((B - 1) / (8 N)) = 0.12 at 8 x 8 bins stays below the settling epsilon 0.2) and runs
// 10 s, long enough for the Markov laws to settle on the ideal plant (about 6 s at N = 512).
inline constexpr BenchmarkPreset kBenchmarkDefault{1024, 20.0, 3};
inline constexpr BenchmarkPreset kBenchmarkQuick{512, 10.0, 2};
// --n-sweep: the N axis as these multiples of the benchmark's N (no run larger than the default's).
inline constexpr std::array<double, 3> kBenchmarkNSweep = {0.25, 0.5, 1.0};

// One law: a controller, optionally with the estimator it runs on ("feedback-local:consensus").
struct BenchmarkLaw {
  std::string name;        // as given
  std::string controller;  // the --controller of its runs
  std::string estimator;   // the --estimator of its runs ("" = the scenario's own)
};
// "A,B:EST,..." (each law once). Throws InputError naming `flag`: an empty name, more than one ':',
// a law listed twice.
std::vector<BenchmarkLaw> parseBenchmarkLaws(const std::string& text, const std::string& flag);

// The extra axis: one parameter and its values ("robots=256,512,1024").
struct BenchmarkAxis {
  std::string name;  // canonical once checked against the scenario; "" = none
  std::vector<std::string> values;
};
// Throws InputError naming `flag`: no '=', an empty name or value, a value listed twice.
BenchmarkAxis parseBenchmarkAxis(const std::string& text, const std::string& flag);

// The median and the range (min..max) of one metric over a cell's seeds. Missing values (NaN: a
// run that did not report the metric) are left out and counted; +inf (a run that never settled)
// takes part as later than every finite time, so that a median is +inf when half or more never settled.
struct SeedSpread {
  double median = std::numeric_limits<double>::quiet_NaN();
  double min = std::numeric_limits<double>::quiet_NaN(), max = std::numeric_limits<double>::quiet_NaN();
  int values = 0;    // finite or +inf values
  int missing = 0;   // NaN values
  int infinite = 0;  // +inf values (never settled)
};
SeedSpread seedSpread(const std::vector<double>& values);

// What the report needs from one run (its summary.json and metrics.csv).
struct BenchmarkRunResult {
  std::string status = "missing";  // ok, failed, refused (the run exited on bad input), interrupted, missing
  std::string refusal;             // the scenario's message where refused
  int exit_code = -1;              // of the run's last attempt (-1: unknown)
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  double hellinger_final = kNaN, total_variation_final = kNaN, l2_reference_final = kNaN;
  double settling_time_s = kNaN;  // +inf: never settled
  double path_length_m = kNaN, effort_m2_per_s = kNaN;
  double contacts_per_robot_s = kNaN;  // the time mean of the contacts column over N
  double max_overlap_m = kNaN;
  double wall_seconds = kNaN;
  std::string settling_metric;
  double settling_epsilon = kNaN;
  std::string version;
  std::vector<double> t, hellinger;  // the run's Hellinger curve (metrics.csv)
};
// Reads a run directory of the pool (exit_code.txt, log.txt, summary.json, metrics.csv).
BenchmarkRunResult readBenchmarkRun(const std::string& run_dir);
// Where a run exited with the bad-input code, its error line ("controller 'x' steers by ..."), else "".
std::string runRefusal(const std::string& run_dir, int exit_code);

// One cell of the table: a law on a plant (at one value of the axis).
struct BenchmarkCell {
  BenchmarkLaw law;
  std::string plant;
  std::string axis_value;  // "" without an axis
  std::string knowledge;   // what its robots must know (the scenario's catalog); "" if it does not say
  std::string refused;     // why the scenario refuses the cell before anything runs; "" if it runs
  std::string key() const;  // unique label: "law|plant|value"
};

struct BenchmarkCellStats {
  int seeds = 0, ok = 0;
  std::string status;  // ok, refused, failed (no seed finished)
  std::string reason;  // refused: the scenario's message
  SeedSpread hellinger, total_variation, l2_reference, settling, path_length, effort, contacts, max_overlap;
  std::string settling_metric;
  double settling_epsilon = std::numeric_limits<double>::quiet_NaN();
  // The Hellinger curve: the median over the seeds at each sample, band min..max (rows aligned by index).
  std::vector<double> t, median, low, high;
};
// The statistics of a cell over its runs (refused cells: no runs).
BenchmarkCellStats aggregateBenchmarkCell(const BenchmarkCell& cell, const std::vector<const BenchmarkRunResult*>& runs,
                                          int seeds);

// What the report says about the setup.
struct BenchmarkSetup {
  std::string scenario;
  double robots = 0, duration_s = 0;       // robots NaN where the axis is the robot count
  int seeds = 0;
  std::string axis;                       // "" without an axis
  std::vector<std::string> plants;
  std::vector<Assignment> overrides;      // --set (and the preset's robots / duration)
  std::vector<std::string> not_registered;  // default laws the scenario lacks
  std::string settling_metric;
  double settling_epsilon = std::numeric_limits<double>::quiet_NaN();
  std::string version;
  std::string command;                    // the benchmark's command line
  std::vector<std::string> figures;       // written figure files (PNG; SVG beside each)
  std::string figures_note;               // what was not drawn, and why
};

std::string benchmarkReportCsv(const std::vector<BenchmarkCell>& cells, const std::vector<BenchmarkCellStats>& stats,
                               const BenchmarkSetup& setup);
std::string benchmarkReportMarkdown(const std::vector<BenchmarkCell>& cells,
                                    const std::vector<BenchmarkCellStats>& stats, const BenchmarkSetup& setup);
// runs.csv: one row per run with its cell, seed, status and figures.
std::string benchmarkRunsCsv(const std::vector<BenchmarkCell>& cells, const std::vector<RunSpec>& runs,
                             const std::vector<std::size_t>& cell_of_run, const std::vector<BenchmarkRunResult>& results);

// The figures: error curves (one panel per plant, and per axis value), accuracy against effort, and,
// where the axis is robots, settling time against N. Returns the PNG files written (SVG beside each).
std::vector<std::string> writeBenchmarkFigures(const std::string& out, const std::vector<BenchmarkCell>& cells,
                                               const std::vector<BenchmarkCellStats>& stats,
                                               const BenchmarkSetup& setup, std::string* note);

// The benchmark command (--help lists its options).
int benchmarkMain(int argc, char** argv);

}  // namespace swarm::scenario::batch

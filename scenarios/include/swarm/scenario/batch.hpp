// Batches of scenario runs (sweep, robustness): each run is a child process of a scenario
// executable with its own output directory; a job pool keeps up to K of them in flight; results
// are read back from the runs' summary.json and metrics.csv. Everything a batch knows about a run
// is on disk, so a killed batch restarts where it stopped and MPI ranks need not talk.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

namespace swarm::scenario::batch {

// One parameter assignment, as passed to the scenario with --set KEY=VALUE.
using Assignment = std::pair<std::string, std::string>;

// One run of a batch.
struct RunSpec {
  std::string name;                       // directory name under DIR/runs/ (sanitised, unique)
  std::vector<Assignment> varied;         // the grid / setting parameters (named in `name`)
  std::vector<Assignment> fixed;          // the same for every run of the batch
  std::uint64_t seed = 1;
  std::string label;                      // grouping key (robustness setting), may be empty
};

// The grid file of `sweep`.
struct GridFile {
  std::string path;
  std::string scenario;                   // executable name in the sweep's bin/ directory
  std::vector<std::uint64_t> seeds;       // default {1}
  std::vector<Assignment> fixed;          // [fixed]
  std::vector<std::pair<std::string, std::vector<std::string>>> grid;  // [grid], keys sorted
};

// What a scenario executable knows beyond this process's own table: the parameters and part names of
// a program with parts of its own (its --list-parameters). Keys and part names only it knows are
// accepted here and their values checked by the program itself (the sweep's --print-config pre-check).
struct ScenarioCatalog {
  std::map<std::string, std::string> parameters;  // name or alias -> canonical name
  // "plant" / "estimator" / "controller" / "target-schedule" -> names
  std::map<std::string, std::vector<std::string>> parts;
  // controller name -> what its robots must know (controllerKnowledgeText) on a central estimator,
  // and where it differs on an estimator that makes each robot's own estimate; absent for a program
  // whose listing has no such lines
  std::map<std::string, std::string> controller_knowledge, controller_knowledge_local;
  std::set<std::string> local_estimators;  // the estimators that make each robot's own estimate
  // What a robot running `controller` on `estimator` must know ("" if the program does not say).
  std::string knowledgeOf(const std::string& controller, const std::string& estimator) const;
  // Why a batch cannot run the program ("" if it can): its "not-batchable REASON" line.
  std::string not_batchable;
  static ScenarioCatalog parse(const std::string& listing);
  bool operator==(const ScenarioCatalog&) const = default;
  // The canonical name of a parameter or alias ('_' and '-' alike); "" if the program has none.
  std::string canonical(const std::string& key) const;
  // "did you mean 'NAME'?" for an unknown key ("" if nothing is close).
  std::string suggest(const std::string& key) const;
  // The registered names of one kind of part ("controller"), as the program lists them.
  const std::vector<std::string>& partsOf(const std::string& kind) const;
  // "did you mean 'NAME'?" for an unknown part of that kind ("" if nothing is close).
  std::string suggestPart(const std::string& kind, const std::string& name) const;
};
// Runs `executable --list-parameters`. Throws InputError naming the executable if it is not a
// scenario program (it does not list its parameters: sweep, robustness, engine_demo ...), or is one
// whose runs a batch cannot read (its not-batchable line: crowding).
ScenarioCatalog queryScenarioCatalog(const std::string& executable);

// The scenario program a batch tool runs and what it accepts: a user's program with parts of its own
// is run as any built-in one, its own registry answering for its parameters and parts.
struct ScenarioProgram {
  std::string name;        // as given (an executable name or a path)
  std::string executable;  // the path that runs
  ScenarioCatalog catalog;
  // Checks a part name against the program's parts of that kind; InputError naming `flag`, suggesting
  // a close name and listing them.
  void requirePart(const std::string& kind, const std::string& name, const std::string& flag) const;
};
// `scenario` is an executable name in the directory of self_path (the batch tool's own), or a path
// to an executable (containing '/'; relative ones from base_dir, default the working directory).
// Throws InputError: no such executable, or not a scenario program.
ScenarioProgram findScenarioProgram(const std::string& scenario, const std::string& self_path,
                                    const std::string& base_dir = "");
// The `scenario` key of a grid file (InputError if the file does not parse or lacks it).
std::string gridScenario(const std::string& text, const std::string& path);

// Parses and validates a grid file. Throws InputError naming the file and key: unknown parameter
// (with a suggestion), empty or non-list grid entries, values out of range, keys a sweep controls
// (seed, out, quiet, config), a missing or oddly named scenario.
GridFile parseGridFile(const std::string& path, const ScenarioCatalog* catalog = nullptr);
GridFile parseGridText(const std::string& text, const std::string& path, const ScenarioCatalog* catalog = nullptr);

// Every combination of the grid times every seed, sorted by name; varied = grid keys in order.
std::vector<RunSpec> expandGrid(const GridFile& grid);

// "alpha=0.03_radius=0.005_seed=1": characters other than [A-Za-z0-9._+=-] become '_', runs of
// them are collapsed, and the result is at most 200 bytes (a hash suffix keeps long names unique).
std::string runDirectoryName(const std::vector<Assignment>& varied, std::uint64_t seed);
std::string sanitiseName(const std::string& text);
// Makes names unique by appending "_2", "_3"... to later duplicates (after sanitising collisions).
void makeNamesUnique(std::vector<RunSpec>& runs);

// The scenario executable next to this one (argv[0] / /proc/self/exe), or the executable a path names
// (see findScenarioProgram). Throws InputError if absent.
std::string findScenarioExecutable(const std::string& scenario, const std::string& self_path,
                                   const std::string& base_dir = "");
std::string selfExecutablePath(const char* argv0);

// Runs exe with args, waits, returns its exit status (128+signal if killed); stdout and stderr
// together in *output. For quick queries such as --print-config.
int runCapture(const std::string& executable, const std::vector<std::string>& args, std::string* output);

// A batch's output directory as one spelling of its place: absolute, symbolic links and "." / ".."
// resolved, no trailing '/'. Every batch tool takes its --out through it, and runIsComplete reads a
// run's recorded --out through it, so a resume finds its runs however DIR was spelled (d, d/, ./d,
// /abs/d, from another working directory).
std::string normaliseOutputDirectory(const std::string& dir);

// The command line of a run (without the executable path): --quiet --out DIR --set k=v ... --set seed=S.
std::vector<std::string> runArguments(const RunSpec& run, const std::string& run_dir);

// --- results ---------------------------------------------------------------------------------

struct Summary {
  bool interrupted = true;
  double l2_error_initial = 0, l2_error_final = 0, wall_seconds = 0, realtime_factor = 0,
         simulated_seconds = 0;
  // packing.required_area_fraction: the disc area fraction p*'s peak asks for (NaN if absent).
  double required_area_fraction = std::numeric_limits<double>::quiet_NaN();
  bool capped = false;   // packing.capped: --feasible-target lowered the target's peak to the limit
  std::string version;  // "version (git commit)" of the run's executable ("" if absent)
  // The law-independent figures (summary.json "evaluation", "effort", "parameters"); NaN where the
  // run's summary lacks them (an older run, the evaluation off, no effort behaviour).
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  double hellinger_final = kNaN, total_variation_final = kNaN, l2_error_reference_final = kNaN;
  double settling_time_s = kNaN;  // +inf where the run never settled (null), NaN where absent
  std::string settling_metric;    // evaluation.settling_metric ("" if absent)
  double settling_epsilon = kNaN;
  double max_overlap_run_m = kNaN;  // evaluation.max_overlap_run_m
  double path_length_mean_m = kNaN, integrated_speed_squared_mean_m2_per_s = kNaN;  // effort.*
  double robots = kNaN;             // parameters.robots
};
// Null if the file is absent or does not parse (a truncated or foreign file).
std::optional<Summary> readSummary(const std::string& path);
std::optional<Summary> parseSummary(const std::string& json_text);

struct Metrics {
  std::vector<std::string> columns;
  std::map<std::string, std::vector<double>> values;  // column -> one value per row
  std::size_t rows() const { return values.empty() ? 0 : values.begin()->second.size(); }
  const std::vector<double>& column(const std::string& name) const;  // throws if absent
};
Metrics parseMetrics(const std::string& csv_text);     // throws std::runtime_error on malformed rows
std::optional<Metrics> readMetrics(const std::string& path);  // null if absent / malformed

// Mean of l2_error over the last 20% of the rows (at least one row).
double plateau(const std::vector<double>& l2_error, double last_fraction = 0.2);
// First t where l2_error <= factor * plateau; NaN if never.
double timeToWithin(const std::vector<double>& t, const std::vector<double>& l2_error, double factor,
                    double plateau_level);

// Per-run figures for the tables.
struct RunFigures {
  std::string status = "missing";  // ok / failed / interrupted / missing
  int exit_code = -1;              // of the last attempt recorded on disk, -1 if unknown
  Summary summary;
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  double plateau = kNaN, time_to_2x = kNaN, mean_contacts = kNaN, max_overlap = kNaN,
         mean_limited_fraction = kNaN;
  // Mean of metrics.csv's heading_error over the samples after t = 0 (plants with headings; else NaN).
  double mean_heading_error = kNaN;
  std::vector<double> t, l2_error;  // the run's error curve (for plots)
  std::vector<double> hellinger;    // its bin-histogram Hellinger curve, where metrics.csv has one
  std::string problem;              // why metrics.csv gave no figures ("" if it did or there is none)
};
RunFigures readRunFigures(const std::string& run_dir);
// readRunFigures of every run under runs_dir; a run whose metrics gave no figures is named on stderr
// as "<tool>: warning: run NAME: why".
std::vector<RunFigures> readAllRunFigures(const std::vector<RunSpec>& runs, const std::string& runs_dir,
                                          const std::string& tool);

// True if run_dir holds a finished run of exactly these arguments: its run.json says "complete"
// with these arguments, and summary.json parses with "interrupted": false.
bool runIsComplete(const std::string& run_dir, const std::vector<std::string>& arguments);

// --- the job pool ----------------------------------------------------------------------------

struct PoolOptions {
  int jobs = 0;                   // 0 = hardware_concurrency
  bool progress = true;           // progress line on stderr (only when stderr is a terminal)
  std::string progress_prefix = "sweep";
};

struct PoolResult {
  int total = 0, skipped = 0, succeeded = 0, failed = 0, not_started = 0;
  int stop_signal = 0;            // SIGINT / SIGTERM if interrupted
  std::vector<std::pair<std::string, std::string>> failures;  // run name, log path
};

// Runs every run not already complete under runs_dir, at most `jobs` at once. Each child gets
// stdout+stderr in runs_dir/<name>/log.txt, its command line in command.txt and its exit status in
// exit_code.txt. A failure does not stop the others. *stop (set by a signal handler) is forwarded
// to every child as that signal; the pool then stops launching and waits for the running ones.
PoolResult runPool(const std::string& executable, const std::vector<RunSpec>& runs, const std::string& runs_dir,
                   const PoolOptions& options, const std::atomic<int>* stop);

// One-line outcome, printed always: "sweep: 4 runs: 2 run, 2 already done, 0 failed (12.3 s)".
std::string finalLine(const std::string& prefix, const PoolResult& result, double seconds);

// Throws InputError("setting 'NAME' is rejected by SCENARIO: its message") unless the scenario
// accepts `query` (a --print-config command line) with --set k=v for each of `varied`. The report
// tools check every setting so before anything runs.
void checkSettingAccepted(const std::string& executable, const std::string& scenario, std::vector<std::string> query,
                          const std::string& setting, const std::vector<Assignment>& varied);
// The scenario's message (its stderr, e.g. "transport: error: ...") where it refuses `query` with
// those assignments; empty where it accepts them.
std::optional<std::string> settingRejection(const std::string& executable, std::vector<std::string> query,
                                            const std::vector<Assignment>& varied);

// What the scenario resolves to under a --print-config command line (`query`, with its --set):
// the numbers the report tools print. Throws InputError("the parameters are rejected by SCENARIO:
// its message") where the scenario refuses them.
struct ScenarioFacts {
  double robots = 0, area_m2 = 0, sigma = 0, duration_s = 0;
  std::string estimator;        // the scenario's estimator (a law without :ESTIMATOR runs on it)
  std::string settling_metric;  // settling-metric ("" if the program has none)
  double settling_epsilon = std::numeric_limits<double>::quiet_NaN();
};
ScenarioFacts queryScenarioFacts(const std::string& executable, const std::string& scenario,
                                 const std::vector<std::string>& query);

// A report tool's runs (robustness, distributed, benchmark): runs_dir created, the pool run with the
// stop signals forwarded, each failure named on stderr as "<tool>: run NAME failed; see LOG", the
// figures read and out/runs.csv written (sweepCsv; a tool with a table of its own passes false).
struct BatchRuns {
  PoolResult result;
  std::vector<RunFigures> figures;
};
BatchRuns runReportBatch(const std::string& tool, const std::string& executable, const std::vector<RunSpec>& runs,
                         const std::string& out, const std::string& runs_dir, int jobs, bool write_runs_csv = true);

// --- the tools' own command lines ------------------------------------------------------------

// One option of a batch tool (sweep, robustness). Values are read by the parameter table's own
// readers, so ranges and messages read as the scenarios' do.
struct ToolOption {
  std::string flag;        // without dashes
  std::string value_name;  // "K", "DIR", ...; "" = a switch
  std::string help;
  std::function<void(const std::string& value)> apply;  // throws InputError("... allowed ...")
};
ToolOption integerOption(std::string flag, std::string help, int& target, long long lo, long long hi);
ToolOption textOption(std::string flag, std::string value_name, std::string help, std::string& target);
ToolOption switchOption(std::string flag, std::string help, bool& target);
// --set KEY=VALUE, collected as given; checkAssignments checks them once the scenario is known.
ToolOption setOption(std::vector<Assignment>& target);
// The assignments with canonical keys, checked against the scenario program's own parameters
// (unknown keys get a suggestion; their values the program itself checks, with --print-config); keys
// in `controlled` are refused with controlled_reason(key). Throws InputError naming `flag`.
std::vector<Assignment> checkAssignments(const ScenarioCatalog& catalog, const std::vector<Assignment>& assignments,
                                         const std::vector<std::string>& controlled,
                                         const std::function<std::string(const std::string&)>& controlled_reason,
                                         const std::string& flag = "--set");

// Parses argv[1..]: --flag V, --flag=V, switches, -h/--help (sets *help), --version (prints the version
// line and exits 0). Other words go to
// *positional, or are an error when it is null. Throws InputError naming the flag, value and range.
void parseToolOptions(int argc, const char* const* argv, const std::vector<ToolOption>& options,
                      std::vector<std::string>* positional, bool* help);
// "A,B,C": the names, trimmed, each once. Throws InputError naming `flag`: an empty name, a name
// listed twice, no name.
std::vector<std::string> parseNameList(const std::string& text, const std::string& flag);
// The options' lines for --help.
std::string toolOptionsHelp(const std::vector<ToolOption>& options);

// --- tables ----------------------------------------------------------------------------------

std::string csvField(const std::string& text);  // quotes if needed
std::string formatNumber(double value);         // shortest round-trip; "" for NaN
// sweep.csv: name, varied keys (union, in order of first appearance), seed, status, exit_code, figures.
std::string sweepCsv(const std::vector<RunSpec>& runs, const std::vector<RunFigures>& figures);

// Mean and sample standard deviation (0 for a single value) of the finite values; NaN if none.
std::pair<double, double> meanStd(const std::vector<double>& values);

}  // namespace swarm::scenario::batch

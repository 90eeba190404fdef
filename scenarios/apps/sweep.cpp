// sweep GRID.toml: every combination of a parameter grid times every seed, run as child processes
// of a scenario executable on all local cores (and over MPI ranks when built with MPI), resumable,
// aggregated into DIR/sweep.csv. See docs/sweeps.md.
#include <swarm/common/files.hpp>
#include <swarm/common/text.hpp>
#include <swarm/common/types.hpp>
#include <swarm/scenario/batch.hpp>
#include <swarm/scenario/outputs.hpp>
#include <swarm/scenario/run.hpp>
#include <swarm/scenario/run_directory.hpp>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>
#include <thread>
#include <unistd.h>
#include <vector>

#ifdef SWARM_WITH_MPI
#include <mpi.h>
#endif

namespace sc = swarm::scenario;
namespace b = swarm::scenario::batch;

namespace {

struct Options {
  std::string out_dir;
  int jobs = 0;
  bool dry_run = false;
  bool help = false;
};

std::vector<b::ToolOption> toolOptions(Options& o) {
  return {b::integerOption("jobs", "parallel runs on this machine (per MPI rank)", o.jobs, 1, 4096),
          b::textOption("out", "DIR", "output directory (default out/<grid file stem>)", o.out_dir),
          b::switchOption("dry-run", "list the runs (and which are already done), run nothing", o.dry_run)};
}

std::string usage(const std::vector<b::ToolOption>& options) {
  return "usage: sweep GRID.toml [--jobs K] [--out DIR] [--dry-run]\n\n"
         "Runs every combination of the [grid] table times every seed of GRID.toml, each as its own\n"
         "scenario process (--quiet --set KEY=VALUE ...) with output in DIR/runs/<name>/, at most K at once\n"
         "(default: all cores, divided among MPI ranks under mpirun). Finished runs are skipped on restart.\n"
         "Writes DIR/sweep.csv. Parts are swept like any parameter (controller = [\"feedback\", ...]).\n"
         "See docs/sweeps.md.\n\n" +
         b::toolOptionsHelp(options) +
         "\nexit codes: 0 all runs ok, 1 some run failed, 2 bad input, 130/143 interrupted (restart to resume)\n";
}

// Every distinct combination is checked before anything runs, the way a run checks itself
// (validateConfig: ranges, relations, target specs, image headers). In-process when the scenario
// executable has exactly this program's parameters and parts (its --list-parameters): its resolved
// defaults are read once (--print-config) and each combination applied to them, so 10,000
// combinations take seconds. A program with parts of its own checks each one itself (--print-config).
void checkEveryCombination(const std::string& exe, const b::GridFile& grid, const std::vector<b::RunSpec>& runs,
                           const std::string& runs_dir, const b::ScenarioCatalog& catalog, bool show_progress) {
  const auto rejected = [&](const b::RunSpec& run, std::string why) {
    while (!why.empty() && why.back() == '\n') why.pop_back();
    return swarm::InputError("grid file '" + grid.path + "': run '" + run.name + "' is rejected by " + grid.scenario +
                             ": " + why);
  };
  std::optional<sc::ScenarioConfig> defaults;
  if (catalog == b::ScenarioCatalog::parse(sc::parameterCatalogText())) {
    std::string printed;
    if (b::runCapture(exe, {"--print-config"}, &printed) == 0) {
      defaults.emplace();
      sc::applyConfigText(*defaults, printed, exe + " --print-config");
    }
  }
  std::size_t distinct = 0;
  for (std::size_t i = 0; i < runs.size(); ++i) distinct += i == 0 || runs[i].varied != runs[i - 1].varied;
  auto last_progress = std::chrono::steady_clock::now();
  std::size_t checked = 0;
  for (std::size_t i = 0; i < runs.size(); ++i) {
    if (i > 0 && runs[i].varied == runs[i - 1].varied) continue;
    ++checked;
    if (show_progress && std::chrono::steady_clock::now() - last_progress > std::chrono::milliseconds(250)) {
      std::fprintf(stderr, "\rsweep: checking combination %zu of %zu   ", checked, distinct);
      last_progress = std::chrono::steady_clock::now();
    }
    if (defaults) {
      sc::ScenarioConfig config = *defaults;
      try {
        for (const auto& [k, v] : runs[i].fixed) sc::setParameter(config, k, v, "--set");
        for (const auto& [k, v] : runs[i].varied) sc::setParameter(config, k, v, "--set");
        sc::setParameter(config, "seed", std::to_string(runs[i].seed), "--set");
        sc::validateConfig(config);
      } catch (const swarm::InputError& error) {
        if (show_progress) std::fprintf(stderr, "\r\033[K");
        throw rejected(runs[i], error.what());
      }
      continue;
    }
    auto args = b::runArguments(runs[i], runs_dir + "/" + runs[i].name);
    args.push_back("--print-config");
    std::string text;
    if (b::runCapture(exe, args, &text) != 0) {
      if (show_progress) std::fprintf(stderr, "\r\033[K");
      throw rejected(runs[i], text);
    }
  }
  if (show_progress) std::fprintf(stderr, "\r\033[K");
}

int sweepMain(int argc, char** argv, int rank, int ranks) {
  const auto start = std::chrono::steady_clock::now();
  Options opt;
  const std::vector<b::ToolOption> options = toolOptions(opt);
  std::vector<std::string> positional;
  b::parseToolOptions(argc, argv, options, &positional, &opt.help);
  if (opt.help) {
    if (rank == 0) sc::writeToStdout(usage(options));
    return 0;
  }
  if (positional.empty()) throw swarm::InputError("no grid file given\n" + usage(options));
  if (positional.size() > 1) throw swarm::InputError("unexpected argument '" + positional[1] + "' (one grid file only)");
  const std::string grid_path = positional[0];
  // The scenario first: a program with parts of its own lists its parameters and parts, so the grid
  // is checked against what the runs will actually accept.
  const std::string text = swarm::readRegularFileOrThrow(grid_path, "grid file", 16u << 20);
  // A path names a program of one's own, relative to the grid file's directory.
  std::string exe;
  b::ScenarioCatalog catalog;
  if (const std::string scenario = b::gridScenario(text, grid_path); !scenario.empty()) {
    try {
      const b::ScenarioProgram program = b::findScenarioProgram(
          scenario, b::selfExecutablePath(argv[0]), std::filesystem::path(grid_path).parent_path().string());
      exe = program.executable;
      catalog = program.catalog;
    } catch (const swarm::InputError& error) {
      throw swarm::InputError("grid file '" + grid_path + "': 'scenario': " + error.what());
    }
  }
  const b::GridFile grid = b::parseGridText(text, grid_path, exe.empty() ? nullptr : &catalog);
  const std::vector<b::RunSpec> runs = b::expandGrid(grid);
  const std::string out = b::normaliseOutputDirectory(
      opt.out_dir.empty() ? "out/" + std::filesystem::path(grid_path).stem().string() : opt.out_dir);
  const std::string runs_dir = out + "/runs";

  checkEveryCombination(exe, grid, runs, runs_dir, catalog, rank == 0 && ::isatty(STDERR_FILENO));

  if (opt.dry_run) {
    if (rank == 0) {
      int done = 0;
      std::string listing;
      for (const auto& r : runs) {
        const std::string dir = runs_dir + "/" + r.name;
        const bool complete = b::runIsComplete(dir, b::runArguments(r, dir));
        done += complete;
        listing += std::string(complete ? "done" : "todo") + "  " + dir + "\n";
      }
      sc::writeToStdout(listing);
      std::fprintf(stderr, "sweep: %zu runs (%d already done), dry run: nothing started\n", runs.size(), done);
    }
    return 0;
  }

  // One sweep at a time in DIR (rank 0 holds the lock for all); its runs stay between restarts.
  std::optional<sc::OutputDirectoryLock> lock;
  std::optional<sc::RunManifest> manifest;
  if (rank == 0) {
    lock.emplace(out);
    manifest.emplace(out, "sweep", std::vector<std::string>(argv + 1, argv + argc), std::vector<std::string>{});
  }
  sc::makeWritableDirectory(runs_dir);
  std::vector<b::RunSpec> mine;
  for (std::size_t i = 0; i < runs.size(); ++i)
    if (static_cast<int>(i % static_cast<std::size_t>(ranks)) == rank) mine.push_back(runs[i]);

  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  b::PoolOptions pool;
  pool.jobs = opt.jobs > 0 ? opt.jobs : std::max(1, cores / ranks);
  pool.progress = rank == 0;
  pool.progress_prefix = ranks > 1 ? "sweep[rank 0]" : "sweep";
  const auto* stop = swarm::scenario::installStopSignalHandlers(false);
  b::PoolResult result = b::runPool(exe, mine, runs_dir, pool, stop);

  int counts[6] = {result.total, result.skipped, result.succeeded, result.failed, result.not_started, result.stop_signal};
#ifdef SWARM_WITH_MPI
  if (ranks > 1) {
    int sums[5] = {};
    int sig = 0;
    MPI_Reduce(counts, sums, 5, MPI_INT, MPI_SUM, 0, MPI_COMM_WORLD);
    MPI_Allreduce(&counts[5], &sig, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
    int failed = 0;
    MPI_Allreduce(&counts[3], &failed, 1, MPI_INT, MPI_SUM, MPI_COMM_WORLD);
    for (int k = 0; k < 5; ++k) counts[k] = rank == 0 ? sums[k] : counts[k];
    counts[3] = failed;
    counts[5] = sig;
    MPI_Barrier(MPI_COMM_WORLD);
  }
#endif
  for (const auto& [name, log] : result.failures)
    std::fprintf(stderr, "sweep: run %s failed; see %s\n", name.c_str(), log.c_str());

  if (rank == 0) {
    const std::vector<b::RunFigures> figures = b::readAllRunFigures(runs, runs_dir, "sweep");
    sc::writeFileAtomically(out + "/sweep.csv", b::sweepCsv(runs, figures));
    b::PoolResult total;
    total.total = counts[0];
    total.skipped = counts[1];
    total.succeeded = counts[2];
    total.failed = counts[3];
    total.not_started = counts[4];
    total.stop_signal = counts[5];
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::fprintf(stderr, "%s; table in %s/sweep.csv\n", b::finalLine("sweep", total, seconds).c_str(), out.c_str());
  }
  const int code = counts[5] != 0 ? sc::exitCodeForSignal(counts[5]) : counts[3] > 0 ? sc::kExitRuntimeError : sc::kExitOk;
  if (manifest)
    manifest->finish(counts[5] != 0 ? sc::RunState::Interrupted : counts[3] > 0 ? sc::RunState::Failed : sc::RunState::Complete,
                     code, counts[3] > 0 ? std::to_string(counts[3]) + " runs failed (see sweep.csv)" : "");
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  int rank = 0, ranks = 1;
#ifdef SWARM_WITH_MPI
  // Only initialise MPI under a launcher: a plain `sweep grid.toml` must not need an MPI runtime.
  const bool under_mpi = std::getenv("OMPI_COMM_WORLD_SIZE") != nullptr || std::getenv("PMI_SIZE") != nullptr ||
                         std::getenv("PMIX_RANK") != nullptr;
  if (under_mpi) {
    MPI_Init(&argc, &argv);
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  }
#endif
  int code = 0;
  try {
    code = sweepMain(argc, argv, rank, ranks);
  } catch (const swarm::InputError& error) {
    if (rank == 0) std::fprintf(stderr, "sweep: error: %s\n", swarm::printableText(error.what()).c_str());
    code = sc::kExitBadInput;
  } catch (const std::exception& error) {
    std::fprintf(stderr, "sweep: error: %s\n", swarm::printableText(error.what()).c_str());
    code = sc::kExitRuntimeError;
#ifdef SWARM_WITH_MPI
    // The other ranks may be waiting in a collective: end them all (bad input, in contrast, is seen
    // by every rank alike before any collective).
    if (under_mpi && ranks > 1) MPI_Abort(MPI_COMM_WORLD, code);
#endif
  }
#ifdef SWARM_WITH_MPI
  if (under_mpi) MPI_Finalize();
#endif
  return code;
}

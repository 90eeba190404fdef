#include <swarm/scenario/run.hpp>

#include <swarm/render/render.hpp>
#include <swarm/scenario/outputs.hpp>
#include <swarm/scenario/ranks.hpp>
#include <swarm/scenario/recorder.hpp>
#include <swarm/scenario/registry.hpp>
#include <swarm/scenario/run_directory.hpp>
#include <swarm/scenario/version.hpp>

#include <swarm/common/stop.hpp>
#include <swarm/common/text.hpp>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <optional>
#include <sstream>
#include <unistd.h>

namespace swarm::scenario {
namespace {

using Clock = std::chrono::steady_clock;

std::string helpText(const ScenarioDefinition& definition) {
  std::ostringstream out;
  out << definition.name << ": " << definition.description << "\n\n"
      << "usage: " << definition.name << " [--config FILE.toml] [--PARAM VALUE ...] [--set PARAM=VALUE ...]\n\n"
      << "  --config FILE     TOML file of parameters (same names as the flags); flags override it\n"
      << "  --set KEY=VALUE   set any parameter (applied last)\n"
      << "  --print-config    print the resolved configuration as TOML and exit\n"
      << "  --list-parameters every parameter and part name, one per line (for sweeps)\n"
      << "  --version         the swarmfield version and git commit\n"
      << "  --help            this text\n\nparameters:\n";
  const ScenarioConfig defaults = scenarioDefaults(definition);
  std::string section;
  for (const ParameterSpec* spec : parameterSpecs()) {
    if (spec->section != section) {
      section = spec->section;
      out << "\n [" << section << "]\n";
    }
    std::string flag = "  --" + spec->name + (spec->is_switch ? "" : " V");
    flag.resize(std::max<std::size_t>(flag.size() + 1, 26), ' ');
    std::string aliases;
    for (const auto& alias : spec->aliases) aliases += (aliases.empty() ? " (also --" : ", --") + alias;
    if (!aliases.empty()) aliases += ")";
    out << flag << spec->help << aliases << (spec->unit.empty() ? "" : " [" + spec->unit + "]") << " (default "
        << spec->format(defaults) << "; " << spec->allowed << ")\n";
  }
  const PartRegistry& registry = PartRegistry::instance();
  out << "\nparts (chosen by --plant, --estimator, --controller, --target-schedule; behaviours apply by their "
         "parameters):\n";
  const auto list = [&out](const char* kind, const auto& registrations) {
    for (const auto& r : registrations) {
      std::string name = std::string("  ") + kind + " " + r.name;
      name.resize(std::max<std::size_t>(name.size() + 1, 26), ' ');
      out << name << r.description << "\n";
    }
  };
  list("plant", registry.plants());
  list("estimator", registry.estimators());
  list("controller", registry.controllers());
  list("target", registry.targetSchedules());
  list("behaviour", registry.behaviours());
  out << "\nexit codes: 0 done, 1 runtime error, 2 bad input, 130/143 interrupted (outputs flushed)\n";
  return out.str();
}

}  // namespace

std::string parameterCatalogText() {
  std::string text;
  for (const ParameterSpec* spec : parameterSpecs()) {
    text += "parameter " + spec->name + "\n";
    for (const auto& alias : spec->aliases) text += "alias " + alias + " " + spec->name + "\n";
  }
  const PartRegistry& registry = PartRegistry::instance();
  for (const auto& r : registry.plants()) text += "part plant " + r.name + "\n";
  for (const auto& r : registry.estimators()) text += "part estimator " + r.name + "\n";
  for (const auto& r : registry.controllers()) text += "part controller " + r.name + "\n";
  // What a robot running each law must know (the benchmark's column), from the law's own traits: on a
  // central estimator, and where it differs on one that makes each robot's own estimate.
  for (const auto& r : registry.controllers()) {
    const std::string central = controllerKnowledgeText(r.traits, false), local = controllerKnowledgeText(r.traits, true);
    text += "knowledge controller " + r.name + " " + central + "\n";
    if (local != central) text += "knowledge controller-on-local-estimates " + r.name + " " + local + "\n";
  }
  for (const auto& r : registry.estimators())
    if (r.traits.local_estimates) text += "local-estimates estimator " + r.name + "\n";
  for (const auto& r : registry.targetSchedules()) text += "part target-schedule " + r.name + "\n";
  return text;
}

ScenarioConfig scenarioDefaults(const ScenarioDefinition& definition) {
  ScenarioConfig config;
  config.scenario = definition.name;
  for (const auto& [name, value] : definition.defaults)
    setParameter(config, name, value, "scenario '" + definition.name + "' defaults");
  if (definition.set_defaults) definition.set_defaults(config);
  config.set_by_user.clear();
  return config;
}

namespace {

std::string flagName(const std::string& arg) { return arg.substr(2, arg.find('=') == std::string::npos ? std::string::npos : arg.find('=') - 2); }

}  // namespace

ParsedCommandLine parseCommandLine(const ScenarioDefinition& definition, int argc, const char* const* argv) {
  ParsedCommandLine parsed;
  ScenarioConfig& config = parsed.config;
  config = scenarioDefaults(definition);

  std::vector<std::string> args(argv + 1, argv + argc);
  // Pass 1: the config file, so that flags override it wherever they stand.
  bool print_config = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--help" || args[i] == "-h") {
      parsed.exit_now = true;
      parsed.printed = helpText(definition);
      return parsed;
    }
    if (args[i] == "--version") {
      parsed.exit_now = true;
      parsed.printed = versionLine(definition.name) + "\n";
      return parsed;
    }
    if (args[i] == "--list-parameters") {  // for sweeps over programs with parts of their own
      parsed.exit_now = true;
      parsed.printed = parameterCatalogText() +
                       (definition.not_batchable.empty() ? "" : "not-batchable " + definition.not_batchable + "\n");
      return parsed;
    }
    if (args[i] == "--config" || args[i].rfind("--config=", 0) == 0) {
      std::string path;
      if (args[i] == "--config") {
        if (i + 1 >= args.size()) throw InputError("--config needs a file path");
        path = args[++i];
      } else {
        path = args[i].substr(9);
      }
      applyConfigFile(config, path);
    }
  }
  // Pass 2: flags in order, --set collected for last.
  std::vector<std::string> sets;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg == "--config") {
      ++i;
      continue;
    }
    if (arg.rfind("--config=", 0) == 0) continue;
    if (arg == "--print-config") {
      print_config = true;
      continue;
    }
    if (arg == "--set") {
      if (i + 1 >= args.size()) throw InputError("--set needs KEY=VALUE");
      sets.push_back(args[++i]);
      continue;
    }
    if (arg.rfind("--set=", 0) == 0) {
      sets.push_back(arg.substr(6));
      continue;
    }
    if (arg.rfind("--", 0) != 0 || arg.size() < 3)
      throw InputError("unexpected argument '" + arg + "' (parameters are given as --NAME VALUE; see --help)");
    const std::string name = flagName(arg);
    const ParameterSpec* spec = findParameter(name);
    if (spec == nullptr) {
      const std::string hint = suggestParameter(name);
      throw InputError("unknown option '--" + name + "'" + (hint.empty() ? "" : " (" + hint + ")") +
                       "; see --help");
    }
    std::string value;
    if (arg.find('=') != std::string::npos) {
      value = arg.substr(arg.find('=') + 1);
    } else if (spec->is_switch) {  // --fields, or --fields false as docs/usage.md writes it
      value = i + 1 < args.size() && parseBooleanWord(args[i + 1]) ? args[++i] : "true";
    } else {
      if (i + 1 >= args.size()) throw InputError("--" + spec->name + " needs a value (" + spec->allowed + ")");
      value = args[++i];
    }
    setParameter(config, spec->name, value, "--" + spec->name);
  }
  for (const std::string& item : sets) {
    const auto eq = item.find('=');
    if (eq == std::string::npos || eq == 0) throw InputError("--set '" + item + "': expected KEY=VALUE");
    setParameter(config, item.substr(0, eq), item.substr(eq + 1), "--set");
  }
  if (print_config) {
    validateConfig(config);
    parsed.exit_now = true;
    parsed.printed = formatConfigToml(config);
  }
  return parsed;
}

namespace {

void printProgress(const SimulationState& s, double duration_s, double wall_s) {
  std::fprintf(stderr, "\r  t = %7.2f / %.2f s   l2_error = %.4g   %.1fx real time   ", s.time_s, duration_s, s.l2_error,
               wall_s > 0 ? s.time_s / wall_s : 0.0);
  std::fflush(stderr);
}

}  // namespace

namespace {

// The run inside its directory: simulation, loop, outputs, summary. Throws what the run throws
// (StopRequested only from before the first control period); runScenario records it in run.json.
void runInDirectory(const ScenarioDefinition& definition, const ScenarioConfig& config,
                    const std::atomic<int>* stop_signal, Clock::time_point wall_start, RunResult& result,
                    const SimulationSetup& setup) {
  const bool quiet = config.params<OutputParams>().quiet;
  const auto shared = std::make_shared<Simulation>(
      config, definition.make_obstacles ? definition.make_obstacles(config) : std::vector<engine::Obstacle>{});
  Simulation& simulation = *shared;
  if (setup) setup(shared);
  requirePhysicsAcrossRanks(simulation.model().parts.plant);
  for (const auto& warning : simulation.warnings()) std::fprintf(stderr, "%s: warning: %s\n", definition.name.c_str(), warning.c_str());
  const std::size_t warnings_printed = simulation.warnings().size();

  RunRecorder recorder(RecorderOptions::of(config), simulation, result.output_directory);
  RunOutcome outcome;
  outcome.scenario = definition.name;
  outcome.l2_initial = simulation.state().l2_error;

  const bool show_progress = !quiet && ::isatty(::fileno(stderr));
  const std::int64_t total_steps = simulation.model().controlPeriods();
  auto last_progress = Clock::now();
  auto t0 = Clock::now();
  recorder.observe();
  outcome.outputs_seconds += std::chrono::duration<double>(Clock::now() - t0).count();
  // Across ranks the stop check is the ranks' meeting after each period (ranks.hpp).
  RankMeetings* const ranks = runMeetings();
  int ranks_signal = ranks != nullptr ? ranks->start(configFingerprint(config)) : 0;
  try {
    while (simulation.state().steps < total_steps) {
      if (const int signal = ranks != nullptr ? ranks_signal : stop_signal != nullptr ? stop_signal->load() : 0; signal != 0) {
        result.interrupted = true;
        result.signal_number = signal;
        break;
      }
      try {
        simulation.advance();
      } catch (const StopRequested& stop) {  // a long period abandoned midway
        result.interrupted = true;
        result.signal_number = ranks != nullptr ? ranks->stopped(stop.signalNumber()) : stop.signalNumber();
        outcome.stopped_mid_period = true;
        break;
      }
      t0 = Clock::now();
      recorder.observe();
      outcome.outputs_seconds += std::chrono::duration<double>(Clock::now() - t0).count();
      if (show_progress && std::chrono::duration<double>(Clock::now() - last_progress).count() > 0.25) {
        printProgress(simulation.state(), simulation.model().duration_s,
                      std::chrono::duration<double>(Clock::now() - wall_start).count());
        last_progress = Clock::now();
      }
      if (ranks != nullptr) ranks_signal = ranks->period();
    }
  } catch (const NumericalFault&) {
    // Keep what was computed (metrics rows, frames, error plot) but write no summary.json:
    // a sweep must not take a failed run for a finished one (run.json says failed).
    if (show_progress) std::fprintf(stderr, "\n");
    recorder.finish();
    throw;
  }
  if (show_progress) std::fprintf(stderr, "\n");
  for (std::size_t k = warnings_printed; k < simulation.warnings().size(); ++k)  // found during the run
    std::fprintf(stderr, "%s: warning: %s\n", definition.name.c_str(), simulation.warnings()[k].c_str());
  t0 = Clock::now();
  recorder.finish();
  outcome.outputs_seconds += std::chrono::duration<double>(Clock::now() - t0).count();

  const SimulationState& s = simulation.state();
  result.wall_seconds = outcome.wall_seconds = std::chrono::duration<double>(Clock::now() - wall_start).count();
  result.simulated_seconds = s.time_s;
  outcome.interrupted = result.interrupted;
  const double loop_seconds = simulation.profile().total + outcome.outputs_seconds;
  writeFileAtomically(result.output_directory + "/summary.json", summaryJson(outcome, config, simulation, recorder));
  if (!quiet)
    std::fprintf(stderr, "%s: l2_error %.4g -> %.4g over %.2f s simulated, %.2f s wall (%.1fx real time)%s; outputs in %s\n",
                 definition.name.c_str(), outcome.l2_initial, s.l2_error, s.time_s, result.wall_seconds,
                 loop_seconds > 0 ? s.time_s / loop_seconds : 0.0, result.interrupted ? ", INTERRUPTED" : "",
                 result.output_directory.c_str());
}

}  // namespace

namespace {

RunResult runScenarioInDirectory(const ScenarioDefinition& definition, const ScenarioConfig& config,
                                 const std::atomic<int>* stop_signal, const std::vector<std::string>& arguments,
                                 const SimulationSetup& setup) {
  RunResult result;
  const auto wall_start = Clock::now();
  result.output_directory = outputDirectory(config);
  const bool quiet = config.params<OutputParams>().quiet;
  const RenderParams& render = config.params<RenderParams>();
  if (render.video && render::findFfmpeg().empty())
    throw InputError("--video needs the ffmpeg program, which is not on PATH (install the Debian package ffmpeg)");
  if (render.frames || render.video) render::parseLayout(render.layout);  // bad layout fails before the run
  validateConfig(config);  // target specs and image headers too: bad input never touches the directory

  // One writer per output directory, and one run in it (docs/reliability.md): the earlier run's
  // files move to DIR/stale-<time>/, run.json says "running" until the run ends.
  const OutputDirectoryLock lock(result.output_directory);
  RunManifest manifest(result.output_directory, definition.name, arguments, scenarioRunOutputs());
  if (!manifest.staleDirectory().empty() && !quiet)
    std::fprintf(stderr, "%s: the earlier run in %s moved to %s\n", definition.name.c_str(),
                 result.output_directory.c_str(), manifest.staleDirectory().c_str());
  try {
    // Across ranks, a failure is settled with the others before run.json records it (ranks.hpp).
    settledAcrossRanks([&] { runInDirectory(definition, config, stop_signal, wall_start, result, setup); });
  } catch (const StopRequested& stop) {  // before the first period: nothing simulated, no summary
    result.interrupted = true;
    result.signal_number = stop.signalNumber();
    manifest.finish(RunState::Interrupted, exitCodeForSignal(stop.signalNumber()),
                    std::string("interrupted during ") + stop.phase() + ", before the first control period: no summary.json");
    if (!quiet)
      std::fprintf(stderr, "%s: interrupted during %s; nothing simulated (see %s/run.json)\n", definition.name.c_str(),
                   stop.phase().c_str(), result.output_directory.c_str());
    return result;
  } catch (const InputError& error) {
    manifest.finish(RunState::Failed, kExitBadInput, error.what());
    throw;
  } catch (const ContractError& error) {
    manifest.finish(RunState::Failed, kExitRuntimeError, std::string("internal error: ") + error.what());
    throw;
  } catch (const std::exception& error) {
    manifest.finish(RunState::Failed, kExitRuntimeError, error.what());
    throw;
  }
  const RankMeetings* ranks = runMeetings();
  const std::string on_rank = ranks != nullptr && ranks->stopRank() >= 0 ? " on rank " + std::to_string(ranks->stopRank()) : "";
  if (result.interrupted)
    manifest.finish(RunState::Interrupted, exitCodeForSignal(result.signal_number),
                    "interrupted by signal " + std::to_string(result.signal_number) + on_rank + " at t = " +
                        formatDouble(result.simulated_seconds) + " s (summary.json says so)");
  else
    manifest.finish(RunState::Complete, kExitOk);
  return result;
}

}  // namespace

RunResult runScenario(const ScenarioDefinition& definition, const ScenarioConfig& config,
                      const std::atomic<int>* stop_signal, const std::vector<std::string>& arguments,
                      const SimulationSetup& setup) {
  return settledAcrossRanks([&] { return runScenarioInDirectory(definition, config, stop_signal, arguments, setup); });
}

namespace {
extern "C" void handleStopSignal(int signal_number) { stopRequest().store(signal_number); }
}  // namespace

const std::atomic<int>* installStopSignalHandlers(bool restart_interrupted_calls) {
  struct sigaction action {};
  action.sa_handler = handleStopSignal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = restart_interrupted_calls ? SA_RESTART : 0;
  for (const int signal_number : {SIGINT, SIGTERM, SIGHUP}) sigaction(signal_number, &action, nullptr);
  return &stopRequest();
}

int runProgram(const std::string& program, const std::function<int()>& body) {
  try {
    return body();
  } catch (const InputError& error) {  // messages may quote input: printed escaped
    std::fprintf(stderr, "%s: error: %s\n", program.c_str(), printableText(error.what()).c_str());
    return kExitBadInput;
  } catch (const ContractError& error) {
    std::fprintf(stderr, "%s: internal error (a bug, please report it): %s\n", program.c_str(),
                 printableText(error.what()).c_str());
    return kExitRuntimeError;
  } catch (const std::exception& error) {
    std::fprintf(stderr, "%s: error: %s\n", program.c_str(), printableText(error.what()).c_str());
    return kExitRuntimeError;
  }
}

int runScenarioMain(const ScenarioDefinition& definition, int argc, char** argv) {
  return runProgram(definition.name, [&] {
    const RunRanksScope ranks(argc, argv);  // under mpirun: one run across the ranks (ranks.hpp)
    if (runMeetings() != nullptr) return runScenarioOnRanks(definition, argc, argv);
    // Handlers first: an interrupt while the command line or a config file is read stops the run too.
    const std::atomic<int>* stop = installStopSignalHandlers(true);
    const ParsedCommandLine parsed = parseCommandLine(definition, argc, argv);
    if (parsed.exit_now) {
      writeToStdout(parsed.printed);
      return parsed.exit_code;
    }
    const RunResult result = runScenario(definition, parsed.config, stop, std::vector<std::string>(argv + 1, argv + argc));
    if (result.interrupted) return exitCodeForSignal(result.signal_number);
    return kExitOk;
  });
}

}  // namespace swarm::scenario

// The common scenario executable: one command line for every scenario, the run loop with its
// outputs, and clean handling of bad input and interrupts.
#pragma once

#include <swarm/engine/world_description.hpp>
#include <swarm/scenario/config.hpp>
#include <swarm/scenario/simulation.hpp>

#include <atomic>
#include <csignal>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace swarm::scenario {

struct ScenarioDefinition {
  std::string name;         // executable name and default output directory out/<name>
  std::string description;  // one line for --help
  // The scenario's defaults, parameter = value as on the command line, before file and flags.
  std::vector<std::pair<std::string, std::string>> defaults;
  // Defaults computed in code, applied after `defaults` (empty for the built-in scenarios).
  std::function<void(ScenarioConfig&)> set_defaults;
  // Obstacles of the scenario's own, added to the configuration's (empty = none).
  std::function<std::vector<engine::Obstacle>(const ScenarioConfig&)> make_obstacles;
  // Why a batch tool cannot run this program ("" if it can): a program whose run is not one scenario
  // run in its directory (crowding: two runs and a comparison). --list-parameters says so.
  std::string not_batchable = "";
};

// A configuration holding the scenario's defaults (none of them counts as set by the user).
ScenarioConfig scenarioDefaults(const ScenarioDefinition& definition);

// The built-in scenarios, one per executable (presets.cpp): transport, obstacles, crowding, mixed,
// failures, relay, spell, large, large10k. The Python module runs them by name too.
const std::vector<ScenarioDefinition>& builtinScenarios();
// By name; InputError listing the built-in names when unknown.
const ScenarioDefinition& builtinScenario(const std::string& name);

// Exit codes of every scenario executable.
inline constexpr int kExitOk = 0;
inline constexpr int kExitRuntimeError = 1;
inline constexpr int kExitBadInput = 2;
inline constexpr int kExitSighup = 129;
inline constexpr int kExitSigint = 130;
inline constexpr int kExitSigterm = 143;

struct ParsedCommandLine {
  ScenarioConfig config;
  bool exit_now = false;  // --help or --print-config handled
  int exit_code = kExitOk;
  std::string printed;    // text for stdout when exit_now
};

// What --list-parameters prints: one line per parameter ("parameter NAME"), alias ("alias ALIAS
// NAME") and part ("part KIND NAME") of this process's registry, and per controller what its robots
// must know ("knowledge controller NAME TEXT", and "knowledge controller-on-local-estimates NAME TEXT"
// where an estimator that makes each robot's own estimate changes it; controllerKnowledgeText) and the
// estimators that make them ("local-estimates estimator NAME").
std::string parameterCatalogText();

// Defaults -> --config file -> flags -> --set (in order). Throws InputError for unknown flags,
// keys or values out of range, naming them and the allowed range.
ParsedCommandLine parseCommandLine(const ScenarioDefinition& definition, int argc, const char* const* argv);

struct RunResult {
  bool interrupted = false;
  int signal_number = 0;
  double wall_seconds = 0.0;
  double simulated_seconds = 0.0;
  std::string output_directory;
};

// Called once the simulation is built, before the first output (a law of one's own: Python's sf.run).
using SimulationSetup = std::function<void(const std::shared_ptr<Simulation>&)>;

// Runs a configured scenario to completion or until *stop_signal becomes non-zero (checked
// once per control period; long phases inside a period poll the process's stopRequest(),
// common/stop.hpp), writing every output. The output directory is locked for the run and holds
// this run alone (run_directory.hpp): `arguments` (the command line, for run.json) say what ran.
// Throws InputError or std::runtime_error; run.json records how the run ended either way.
RunResult runScenario(const ScenarioDefinition& definition, const ScenarioConfig& config,
                      const std::atomic<int>* stop_signal, const std::vector<std::string>& arguments = {},
                      const SimulationSetup& setup = {});

// Installs SIGINT, SIGTERM and SIGHUP handlers that store the signal's number in the returned flag
// (swarm::stopRequest(): one per process, 0 until a signal arrives), so a loop can stop at a safe
// point and flush, and a long phase anywhere can stop within about a second.
// restart_interrupted_calls: blocking calls resume after the handler (SA_RESTART: a scenario's
// file and pipe writes carry on), or fail with EINTR (the batch pool's wait for its children
// returns, so it can forward the signal).
const std::atomic<int>* installStopSignalHandlers(bool restart_interrupted_calls);

// The exit code of a run stopped by this signal (SIGTERM 143, SIGHUP 129, else 130).
inline int exitCodeForSignal(int signal_number) {
  return signal_number == SIGTERM ? kExitSigterm : signal_number == SIGHUP ? kExitSighup : kExitSigint;
}

// Runs body() and turns what it throws into a message on stderr, prefixed by the program's name,
// and an exit code: InputError 2 (bad input), ContractError 1 (an internal error: a bug), any
// other exception 1. Every executable's main() goes through it.
int runProgram(const std::string& program, const std::function<int()>& body);

// main() of a scenario executable: parses, runs, reports errors, returns the exit code.
int runScenarioMain(const ScenarioDefinition& definition, int argc, char** argv);

}  // namespace swarm::scenario

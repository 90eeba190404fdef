// An infeasible target: two blobs whose peaks ask for ~2.5x the area discs of 1 cm can pack.
// Always runs twice, with the target as given (out/crowding/uncapped) and capped at the packing
// limit (--feasible-target, out/crowding/capped), then writes compare.md and compare.csv: final
// L2 error against both targets, contacts and overlap (docs/scenarios.md).
#include <swarm/common/files.hpp>
#include <swarm/scenario/model.hpp>
#include <swarm/scenario/outputs.hpp>
#include <swarm/scenario/ranks.hpp>
#include <swarm/scenario/recorder.hpp>
#include <swarm/scenario/run.hpp>
#include <swarm/scenario/run_directory.hpp>

#include <csignal>
#include <cstdio>

namespace {

using namespace swarm::scenario;

std::string number(const std::string& summary, const char* key) {
  const auto value = findJsonNumber(summary, key);
  if (!value) return "";
  char text[32];
  std::snprintf(text, sizeof text, "%.4g", *value);
  return text;
}

int run(const ScenarioDefinition& definition, int argc, char** argv) {
  if (const int ranks = launcherRankCount(); ranks > 1)  // each rank would run both runs into one directory
    throw swarm::InputError("started as one of " + std::to_string(ranks) +
                            " MPI ranks: crowding's two runs and their comparison run in one process; for a run "
                            "across ranks, run transport under mpirun with crowding's parameters (radius = 0.01, "
                            "mass = 0.04, duration = 20, feasible-target = false or true, --physics-regions K)");
  const std::atomic<int>* stop_signal = installStopSignalHandlers(true);
  const ParsedCommandLine parsed = parseCommandLine(definition, argc, argv);
  if (parsed.exit_now) {
    writeToStdout(parsed.printed);
    return parsed.exit_code;
  }
  validateConfig(parsed.config);  // before the directory is touched
  const std::string dir = outputDirectory(parsed.config);
  const std::vector<std::string> arguments(argv + 1, argv + argc);
  // Both runs and the comparison are one run of crowding: an earlier one moves aside as a whole.
  const OutputDirectoryLock lock(dir);
  RunManifest manifest(dir, definition.name, arguments, {"run.json", "compare.csv", "compare.md", "uncapped", "capped"});
  std::string csv = "run,feasible_target,l2_error_initial,l2_error_final_vs_uncapped_target,"
                    "l2_error_final_vs_capped_target,contacts_final,max_overlap_final_m\n";
  std::string md = "| run | l2 initial | final l2 vs uncapped target | final l2 vs capped target | contacts | max overlap [m] |\n"
                   "| --- | --- | --- | --- | --- | --- |\n";
  for (const bool capped : {false, true}) {
    ScenarioConfig config = parsed.config;
    config.params<TargetParams>().feasible = capped;
    config.params<OutputParams>().out_dir = dir + (capped ? "/capped" : "/uncapped");
    const RunResult result = runScenario(definition, config, stop_signal, arguments);
    if (result.interrupted) {
      const int code = exitCodeForSignal(result.signal_number);
      manifest.finish(RunState::Interrupted, code, "interrupted during the " + std::string(capped ? "capped" : "uncapped") + " run");
      return code;
    }
    const std::string summary = swarm::readRegularFileOrThrow(outputDirectory(config) + "/summary.json", "crowding: summary");
    const std::string name = capped ? "capped" : "uncapped";
    const std::string fields[] = {number(summary, "l2_error_initial"), number(summary, "l2_error_final_vs_uncapped_target"),
                                  number(summary, "l2_error_final_vs_capped_target"), number(summary, "contacts_final"),
                                  number(summary, "max_overlap_final_m")};
    csv += name + "," + (capped ? "true" : "false");
    md += "| " + name;
    for (const auto& field : fields) {
      csv += "," + field;
      md += " | " + field;
    }
    csv += "\n";
    md += " |\n";
  }
  writeFileAtomically(dir + "/compare.csv", csv);
  writeFileAtomically(dir + "/compare.md", "# crowding: target as given vs capped at the packing limit\n\n" + md);
  if (!parsed.config.params<OutputParams>().quiet) std::fprintf(stderr, "%s", md.c_str());
  manifest.finish(RunState::Complete, kExitOk);
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  const ScenarioDefinition& crowding = builtinScenario("crowding");
  return runProgram(crowding.name, [&] { return run(crowding, argc, argv); });
}

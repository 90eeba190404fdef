// One run per output directory, one writer per output directory (docs/reliability.md).
//
//   OutputDirectoryLock lock(dir);   // DIR/.lock, flock: a second writer is refused (InputError)
//   RunManifest manifest(dir, ...);  // earlier run moved to DIR/stale-<time>/, run.json "running"
//   ... write the outputs ...
//   manifest.finish(RunState::Complete, 0);  // run.json completed last
//
// A directory holds a finished run exactly when its run.json says "state": "complete". A run that
// is killed leaves "running" (and no process holds DIR/.lock); one that fails or is interrupted says
// so, with its exit code and message. Nothing an earlier run wrote stays beside the new run's files:
// it is in DIR/stale-<time>/, never deleted.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace swarm::scenario {

// Holds an exclusive flock on DIR/.lock while alive; the kernel releases it when the process dies,
// however it dies. The file keeps the holder's pid, for the message a second writer gets.
class OutputDirectoryLock {
 public:
  // Creates dir if needed (makeWritableDirectory). Throws InputError naming the directory and the
  // pid that holds it if another process does.
  explicit OutputDirectoryLock(const std::string& dir);
  ~OutputDirectoryLock();
  OutputDirectoryLock(const OutputDirectoryLock&) = delete;
  OutputDirectoryLock& operator=(const OutputDirectoryLock&) = delete;

 private:
  int fd_ = -1;
};

enum class RunState { Running, Complete, Interrupted, Failed };
const char* runStateName(RunState state);

// DIR/run.json: what ran (program, arguments, pid, times) and how it ended.
class RunManifest {
 public:
  // Under the directory's lock: moves the entries of `earlier_outputs` that exist in dir (run.json
  // first, so a crash midway never leaves a complete-looking run) into dir/stale-<UTC time>/, then
  // writes run.json with "state": "running". A directory holds one tool's run: everything another
  // tool writes moves aside too (a crowding run's compare.md under transport, a sweep's runs/ under
  // robustness), and, when run.json names another tool, this tool's own names as well (a batch
  // resumes only its own runs). Throws std::runtime_error if it cannot.
  RunManifest(std::string dir, std::string program, std::vector<std::string> arguments,
              const std::vector<std::string>& earlier_outputs);
  // A manifest never finished by its owner (an exception went past) records "failed".
  ~RunManifest();
  RunManifest(const RunManifest&) = delete;
  RunManifest& operator=(const RunManifest&) = delete;

  // Where the earlier run went ("" if there was none).
  const std::string& staleDirectory() const { return stale_dir_; }

  // Rewrites run.json with the final state. Never throws: if it cannot write, it says so on stderr
  // and run.json keeps "running", which still marks the run unfinished.
  void finish(RunState state, int exit_code, const std::string& message = "") noexcept;

 private:
  std::string text(RunState state, int exit_code, const std::string& message) const;

  std::string dir_, program_, started_utc_, stale_dir_;
  std::vector<std::string> arguments_;
  bool finished_ = false;
};

struct RunManifestRecord {
  std::string state;                   // running, complete, interrupted, failed
  std::string program;                 // the tool that ran (transport, crowding, sweep ...)
  std::vector<std::string> arguments;  // the command line after the program
};
// DIR/run.json read back; null if absent or not a manifest.
std::optional<RunManifestRecord> readRunManifest(const std::string& dir);

// Every top-level name a scenario run writes in its directory (what a new run moves aside).
const std::vector<std::string>& scenarioRunOutputs();

}  // namespace swarm::scenario

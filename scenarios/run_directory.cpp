#include <swarm/scenario/run_directory.hpp>

#include <swarm/common/files.hpp>
#include <swarm/common/types.hpp>
#include <swarm/scenario/outputs.hpp>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fcntl.h>
#include <stdexcept>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

namespace swarm::scenario {
namespace {

std::string utcNow(const char* format) {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  ::gmtime_r(&now, &utc);
  char text[32];
  std::strftime(text, sizeof text, format, &utc);
  return text;
}

bool exists(const std::string& path) {
  struct stat info {};
  return ::lstat(path.c_str(), &info) == 0;
}

// DIR/stale-<UTC time>[-K]: a new name, created empty.
std::string makeStaleDirectory(const std::string& dir) {
  const std::string base = dir + "/stale-" + utcNow("%Y%m%d-%H%M%S");
  for (int k = 1; k < 1000; ++k) {
    const std::string path = k == 1 ? base : base + "-" + std::to_string(k);
    if (::mkdir(path.c_str(), 0755) == 0) return path;
    if (errno != EEXIST)
      throw std::runtime_error("cannot create '" + path + "' for the earlier run's files: " + std::strerror(errno));
  }
  throw std::runtime_error("cannot find a free name '" + base + "-K' for the earlier run's files");
}

}  // namespace

OutputDirectoryLock::OutputDirectoryLock(const std::string& dir) {
  makeWritableDirectory(dir);
  const std::string path = dir + "/.lock";
  // O_CLOEXEC: ffmpeg and a batch's children must not inherit (and so hold) the lock.
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw InputError("output directory '" + dir + "': cannot open '" + path + "': " + std::strerror(errno));
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int error = errno;
    char holder[32] = {};
    const ssize_t n = ::pread(fd_, holder, sizeof holder - 1, 0);
    std::string pid = n > 0 ? std::string(holder, static_cast<std::size_t>(n)) : "";
    while (!pid.empty() && (pid.back() == '\n' || pid.back() == ' ')) pid.pop_back();
    ::close(fd_);
    fd_ = -1;
    if (error == EWOULDBLOCK)
      throw InputError("output directory '" + dir + "' is in use by another run (" +
                       (pid.empty() ? std::string("a process") : "pid " + pid) + " holds '" + path +
                       "'): wait for it to end, or choose another --out");
    throw InputError("output directory '" + dir + "': cannot lock '" + path + "': " + std::strerror(error));
  }
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
    // The lock holds without the pid; only a refused writer's message loses it.
  }
}

OutputDirectoryLock::~OutputDirectoryLock() {
  if (fd_ >= 0) ::close(fd_);  // closing releases the flock
}

const char* runStateName(RunState state) {
  switch (state) {
    case RunState::Running: return "running";
    case RunState::Complete: return "complete";
    case RunState::Interrupted: return "interrupted";
    case RunState::Failed: return "failed";
  }
  return "?";
}

namespace {

// What each tool writes at the top of its directory. A scenario executable (transport, obstacles, a
// program of one's own ...) writes scenarioRunOutputs(); the other tools are named here.
struct ToolOutputs {
  const char* tool;
  std::vector<std::string> names;
};
const std::vector<ToolOutputs>& toolOutputs() {
  static const std::vector<ToolOutputs> tools = {
      {"scenario", scenarioRunOutputs()},
      {"crowding", {"run.json", "compare.csv", "compare.md", "uncapped", "capped"}},
      {"sweep", {"run.json", "sweep.csv", "runs"}},
      {"robustness", {"run.json", "runs", "runs.csv", "report.csv", "report.md", "compare.png", "compare.svg"}},
      {"distributed",
       {"run.json", "runs", "runs.csv", "report.csv", "report.md", "plateau.png", "plateau.svg", "disagreement.png",
        "disagreement.svg"}},
      {"benchmark",
       {"run.json", "runs", "runs.csv", "report.csv", "report.md", "errors.png", "errors.svg", "accuracy_vs_effort.png",
        "accuracy_vs_effort.svg", "settling_vs_n.png", "settling_vs_n.svg"}},
  };
  return tools;
}

const ToolOutputs& toolOf(const std::string& program) {
  for (const ToolOutputs& tool : toolOutputs())
    if (program == tool.tool) return tool;
  return toolOutputs().front();  // every other program is a scenario executable
}

}  // namespace

RunManifest::RunManifest(std::string dir, std::string program, std::vector<std::string> arguments,
                         const std::vector<std::string>& earlier_outputs)
    : dir_(std::move(dir)), program_(std::move(program)), started_utc_(utcNow("%Y-%m-%dT%H:%M:%SZ")),
      arguments_(std::move(arguments)) {
  // One run of one tool per directory: what another tool wrote here moves aside whatever this one
  // keeps (a batch's runs/ stays only for a batch of the same tool, which resumes them).
  const ToolOutputs& own = toolOf(program_);
  const std::optional<RunManifestRecord> earlier = readRunManifest(dir_);
  const bool same_tool = !earlier || &toolOf(earlier->program) == &own;
  std::vector<std::string> moved = earlier_outputs;
  const auto add = [&moved](const std::string& name) {
    if (std::find(moved.begin(), moved.end(), name) == moved.end()) moved.push_back(name);
  };
  if (!same_tool)
    for (const std::string& name : own.names) add(name);
  for (const ToolOutputs& tool : toolOutputs())
    if (&tool != &own)
      for (const std::string& name : tool.names)
        if (std::find(own.names.begin(), own.names.end(), name) == own.names.end()) add(name);
  for (const std::string& name : moved)
    for (const std::string& entry : {name, name + ".tmp"}) {
      const std::string from = dir_ + "/" + entry;
      if (!exists(from)) continue;
      if (stale_dir_.empty()) stale_dir_ = makeStaleDirectory(dir_);
      const std::string to = stale_dir_ + "/" + entry;
      if (std::rename(from.c_str(), to.c_str()) != 0)
        throw std::runtime_error("cannot move the earlier run's '" + from + "' aside to '" + to + "': " +
                                 std::strerror(errno));
    }
  writeFileAtomically(dir_ + "/run.json", text(RunState::Running, 0, ""));
}

std::string RunManifest::text(RunState state, int exit_code, const std::string& message) const {
  JsonObject manifest;
  manifest.add("state", runStateName(state)).add("program", program_);
  std::string arguments = "[";
  for (const std::string& argument : arguments_) arguments += (arguments.size() > 1 ? ", " : "") + jsonString(argument);
  manifest.addRaw("arguments", arguments + "]").add("pid", static_cast<std::int64_t>(::getpid()))
      .add("started_utc", started_utc_);
  if (state != RunState::Running)
    manifest.add("finished_utc", utcNow("%Y-%m-%dT%H:%M:%SZ")).add("exit_code", exit_code);
  if (!message.empty()) manifest.add("message", message);
  if (!stale_dir_.empty()) manifest.add("earlier_run_moved_to", stale_dir_);
  manifest.add("note", "the outputs beside this file are one run's; they are finished only when state is "
                       "'complete'. 'running' while no process holds .lock: the run was killed");
  return manifest.str() + "\n";
}

RunManifest::~RunManifest() {
  // Left without an end recorded: an exception went past the owner. Still not a finished run.
  finish(RunState::Failed, 1, "ended by an error (see the program's messages)");
}

void RunManifest::finish(RunState state, int exit_code, const std::string& message) noexcept {
  if (finished_) return;
  finished_ = true;
  try {
    writeFileAtomically(dir_ + "/run.json", text(state, exit_code, message));
  } catch (const std::exception& error) {
    std::fprintf(stderr, "%s: warning: run.json not completed (it still says 'running'): %s\n", program_.c_str(),
                 error.what());
  }
}

std::optional<RunManifestRecord> readRunManifest(const std::string& dir) {
  const FileRead file = readRegularFile(dir + "/run.json", 1u << 20);
  if (!file.ok()) return std::nullopt;
  const auto scalars = readJsonScalars(file.bytes);
  if (!scalars) return std::nullopt;
  RunManifestRecord record;
  bool has_state = false;
  for (const auto& [key, value] : *scalars) {
    const bool is_string = !value.empty() && value[0] == '"';
    if (key == "state" && is_string) {
      record.state = value.substr(1);
      has_state = true;
    } else if (key == "program" && is_string) {
      record.program = value.substr(1);
    } else if (key.rfind("arguments[", 0) == 0 && is_string) {
      record.arguments.push_back(value.substr(1));
    }
  }
  if (!has_state) return std::nullopt;
  return record;
}

const std::vector<std::string>& scenarioRunOutputs() {
  // run.json first: once it is gone the directory no longer looks like a finished run.
  static const std::vector<std::string> names = {"run.json",  "summary.json", "metrics.csv", "trajectory.csv",
                                                 "fields",    "frames",       "video.mp4",   "error.png",
                                                 "error.svg", "figure.png",   "figure.svg",
                                                 "replay"};
  return names;
}

}  // namespace swarm::scenario

// The job pool: child processes of a scenario executable, at most K at once, each with its log,
// command line and exit status on disk; interrupts forwarded.
#include <swarm/scenario/batch.hpp>

#include "batch_internal.hpp"

#include <swarm/scenario/outputs.hpp>
#include <swarm/scenario/ranks.hpp>
#include <swarm/scenario/run.hpp>
#include <swarm/scenario/run_directory.hpp>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <map>
#include <sys/prctl.h>
#include <stdexcept>
#include <sys/stat.h>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

namespace swarm::scenario::batch {
namespace fs = std::filesystem;
namespace {

constexpr int kExitSigtermCode = 143;

std::string formatDuration(double seconds) {
  char buf[32];
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  if (seconds < 60) std::snprintf(buf, sizeof buf, "%.0fs", seconds);
  else if (seconds < 3600) std::snprintf(buf, sizeof buf, "%dm%02ds", static_cast<int>(seconds) / 60, static_cast<int>(seconds) % 60);
  else std::snprintf(buf, sizeof buf, "%dh%02dm", static_cast<int>(seconds) / 3600, (static_cast<int>(seconds) / 60) % 60);
  return buf;
}

}  // namespace

std::string selfExecutablePath(const char* argv0) {
  std::error_code ec;
  const auto p = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) return p.string();
  return fs::absolute(argv0, ec).string();
}

std::string findScenarioExecutable(const std::string& scenario, const std::string& self_path, const std::string& base_dir) {
  if (scenario.find('/') != std::string::npos) {  // a path: a program of one's own anywhere
    const fs::path exe = fs::path(scenario).is_absolute() || base_dir.empty() ? fs::path(scenario) : fs::path(base_dir) / scenario;
    if (::access(exe.c_str(), X_OK) != 0 || fs::is_directory(exe))
      throw InputError("scenario '" + scenario + "': " + exe.string() + " is not an executable file");
    return exe.string();
  }
  const fs::path dir = fs::path(self_path).parent_path();
  const fs::path exe = dir / scenario;
  if (::access(exe.c_str(), X_OK) != 0 || fs::is_directory(exe)) {
    std::string known;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir, ec))
      if (e.is_regular_file() && ::access(e.path().c_str(), X_OK) == 0) known += (known.empty() ? "" : ", ") + e.path().filename().string();
    throw InputError("scenario '" + scenario + "': no executable " + exe.string() + " (executables there: " + known + ")");
  }
  return exe.string();
}

ScenarioProgram findScenarioProgram(const std::string& scenario, const std::string& self_path, const std::string& base_dir) {
  ScenarioProgram program;
  program.name = scenario;
  program.executable = findScenarioExecutable(scenario, self_path, base_dir);
  try {
    program.catalog = queryScenarioCatalog(program.executable);
  } catch (const InputError& error) {
    throw InputError("scenario '" + scenario + "': " + error.what());
  }
  return program;
}

namespace {

// Starts executable with args, its stdout and stderr on output_fd, stdin from /dev/null, default
// handling of the stop signals and an empty signal mask. PR_SET_PDEATHSIG sends it SIGTERM when
// this process dies, however it dies (a SIGKILLed batch must not leave its runs behind: each one
// stops as an interrupted run). fork + exec, because posix_spawn cannot set the death signal;
// between the two only async-signal-safe calls, on what was prepared before the fork.
pid_t spawnChild(const std::string& executable, const std::vector<std::string>& args, int output_fd) {
  std::vector<char*> argv{const_cast<char*>(executable.c_str())};
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const std::vector<std::string> environment = environmentWithoutLauncher();  // a run of its own under mpirun
  std::vector<char*> envp;
  for (const auto& e : environment) envp.push_back(const_cast<char*>(e.c_str()));
  envp.push_back(nullptr);
  const std::string exec_failed = "cannot execute " + executable + "\n";
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error("cannot start " + executable + ": fork: " + std::strerror(errno));
  if (pid == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) ::_exit(kExitSigtermCode);  // the batch died before prctl took effect
    ::dup2(output_fd, STDOUT_FILENO);
    ::dup2(output_fd, STDERR_FILENO);
    const int null_fd = ::open("/dev/null", O_RDONLY);
    if (null_fd >= 0) ::dup2(null_fd, STDIN_FILENO);
    struct sigaction defaults {};
    defaults.sa_handler = SIG_DFL;
    for (const int signal_number : {SIGINT, SIGTERM, SIGHUP, SIGPIPE}) ::sigaction(signal_number, &defaults, nullptr);
    sigset_t none;
    sigemptyset(&none);
    ::sigprocmask(SIG_SETMASK, &none, nullptr);
    ::execve(executable.c_str(), argv.data(), envp.data());
    [[maybe_unused]] const ssize_t ignored = ::write(STDERR_FILENO, exec_failed.data(), exec_failed.size());
    ::_exit(127);
  }
  return pid;
}

}  // namespace

int runCapture(const std::string& executable, const std::vector<std::string>& args, std::string* output) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) throw std::runtime_error(std::string("pipe: ") + std::strerror(errno));
  pid_t pid = 0;
  try {
    pid = spawnChild(executable, args, fds[1]);
  } catch (...) {
    ::close(fds[0]);
    ::close(fds[1]);
    throw;
  }
  ::close(fds[1]);
  std::string text;
  char buf[4096];
  ssize_t n = 0;
  while ((n = ::read(fds[0], buf, sizeof buf)) != 0) {
    if (n < 0) {
      if (errno == EINTR) continue;
      break;
    }
    text.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fds[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (output) *output = text;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

std::vector<std::string> runArguments(const RunSpec& run, const std::string& run_dir) {
  std::vector<std::string> args{"--quiet", "--out", run_dir};
  for (const auto& [k, v] : run.fixed) args.push_back("--set"), args.push_back(k + "=" + v);
  for (const auto& [k, v] : run.varied) args.push_back("--set"), args.push_back(k + "=" + v);
  args.push_back("--set");
  args.push_back("seed=" + std::to_string(run.seed));
  return args;
}


std::string joinArguments(const std::vector<std::string>& arguments) {
  std::string text;
  for (const auto& a : arguments) text += a + "\n";
  return text;
}

std::string normaliseOutputDirectory(const std::string& dir) {
  if (dir.empty()) return dir;
  std::error_code ec;
  fs::path path = fs::weakly_canonical(fs::absolute(dir, ec), ec);
  if (ec) path = fs::absolute(dir, ec).lexically_normal();
  std::string text = path.string();
  while (text.size() > 1 && text.back() == '/') text.pop_back();
  return text;
}

namespace {

// The arguments with the value of --out in its normal spelling.
std::vector<std::string> withNormalOut(std::vector<std::string> arguments) {
  for (std::size_t i = 0; i + 1 < arguments.size(); ++i)
    if (arguments[i] == "--out") arguments[i + 1] = normaliseOutputDirectory(arguments[i + 1]);
  return arguments;
}

}  // namespace

bool runIsComplete(const std::string& run_dir, const std::vector<std::string>& arguments) {
  // run.json is the run's own record of what ran and whether it finished (docs/reliability.md).
  const auto manifest = readRunManifest(run_dir);
  if (!manifest || manifest->state != "complete" || withNormalOut(manifest->arguments) != withNormalOut(arguments))
    return false;
  const auto summary = readSummary(run_dir + "/summary.json");
  return summary && !summary->interrupted;
}


// --- the job pool ----------------------------------------------------------------------------

PoolResult runPool(const std::string& executable, const std::vector<RunSpec>& runs, const std::string& runs_dir,
                   const PoolOptions& options, const std::atomic<int>* stop) {
  PoolResult result;
  result.total = static_cast<int>(runs.size());
  const int jobs = std::max(1, options.jobs > 0 ? options.jobs : static_cast<int>(std::thread::hardware_concurrency()));
  const bool tty = options.progress && ::isatty(STDERR_FILENO);
  const auto start = std::chrono::steady_clock::now();

  struct Pending {
    const RunSpec* run;
    std::string dir;
    std::vector<std::string> args;
  };
  std::vector<Pending> queue;
  for (const auto& run : runs) {
    Pending p{&run, runs_dir + "/" + run.name, {}};
    p.args = runArguments(run, p.dir);
    if (runIsComplete(p.dir, p.args)) ++result.skipped;
    else queue.push_back(std::move(p));
  }
  std::map<pid_t, const Pending*> running;
  std::size_t next = 0;
  int done_now = 0;
  bool forwarded = false;
  double done_wall = 0;

  const auto progress = [&] {
    if (!tty) return;
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const int finished = done_now;
    const int remaining = static_cast<int>(queue.size()) - finished;
    const double eta = finished > 0 ? elapsed / finished * remaining : kNaN;
    (void)done_wall;
    std::fprintf(stderr, "\r%s: %d/%d done (%d skipped), %d running, %d failed, ETA %s   ",
                 options.progress_prefix.c_str(), result.skipped + finished, result.total, result.skipped,
                 static_cast<int>(running.size()), result.failed, formatDuration(eta).c_str());
    std::fflush(stderr);
  };

  const auto launch = [&](const Pending& p) {
    // What an earlier attempt left is the run's to move aside (run.json records the arguments, so a
    // finished run of other parameters is never taken for this one).
    makeWritableDirectory(p.dir);
    writeFileAtomically(p.dir + "/command.txt", joinArguments(p.args));
    const std::string log = p.dir + "/log.txt";
    const int log_fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (log_fd < 0) throw std::runtime_error("cannot write '" + log + "': " + std::strerror(errno));
    pid_t pid = 0;
    try {
      pid = spawnChild(executable, p.args, log_fd);
    } catch (...) {
      ::close(log_fd);
      throw;
    }
    ::close(log_fd);
    running[pid] = &p;
  };
  const auto record_exit = [&](const Pending& p, int code) {
    const std::string text = std::to_string(code) + "\n";
    try {
      writeFileAtomically(p.dir + "/exit_code.txt", text);
    } catch (const std::exception& error) {
      std::fprintf(stderr, "%s: warning: %s\n", options.progress_prefix.c_str(), error.what());
    }
  };
  // On any failure of the pool itself (a full disk, ...): stop every child and wait for it, then
  // report. A batch never exits while its runs go on.
  const auto stop_children = [&] {
    for (const auto& [pid, p] : running) ::kill(pid, SIGTERM);
    for (const auto& [pid, p] : running) {
      int status = 0;
      while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
      }
      record_exit(*p, WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status));
    }
    running.clear();
  };

  try {
    while (true) {
      const int sig = stop ? stop->load() : 0;
      if (sig != 0 && !forwarded) {
        result.stop_signal = sig;
        for (const auto& [pid, p] : running) ::kill(pid, sig);
        forwarded = true;
      }
      while (sig == 0 && next < queue.size() && static_cast<int>(running.size()) < jobs) launch(queue[next++]);
      if (running.empty()) break;
      progress();
      int status = 0;
      const pid_t pid = ::waitpid(-1, &status, WNOHANG);
      if (pid <= 0) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
        continue;
      }
      const auto it = running.find(pid);
      if (it == running.end()) continue;
      const Pending& p = *it->second;
      running.erase(it);
      const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      record_exit(p, code);
      ++done_now;
      if (code == 0 && runIsComplete(p.dir, p.args)) {
        ++result.succeeded;
      } else if (forwarded && (code == 129 || code == 130 || code == 143)) {  // 128 + SIGHUP, SIGINT, SIGTERM
        ++result.not_started;  // interrupted: rerun next time
      } else {
        ++result.failed;
        result.failures.emplace_back(p.run->name, p.dir + "/log.txt" +
                                                      (code == 0 ? std::string(" (it exited 0 without leaving a complete "
                                                                               "run.json and summary.json there)")
                                                                 : ""));
      }
    }
  } catch (...) {
    if (tty) std::fprintf(stderr, "\r\033[K");
    stop_children();
    throw;
  }
  result.not_started += static_cast<int>(queue.size() - next);
  if (tty) std::fprintf(stderr, "\r\033[K");
  return result;
}

std::string finalLine(const std::string& prefix, const PoolResult& r, double seconds) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s: %d runs: %d ran, %d already done, %d failed%s (%.1f s)", prefix.c_str(), r.total,
                r.succeeded + r.failed, r.skipped, r.failed,
                r.stop_signal ? (", INTERRUPTED, " + std::to_string(r.not_started) + " left for a restart").c_str() : "",
                seconds);
  return buf;
}

std::optional<std::string> settingRejection(const std::string& executable, std::vector<std::string> query,
                                            const std::vector<Assignment>& varied) {
  for (const auto& [k, v] : varied) query.push_back("--set"), query.push_back(k + "=" + v);
  std::string text;
  if (runCapture(executable, query, &text) == 0) return std::nullopt;
  while (!text.empty() && text.back() == '\n') text.pop_back();
  return text;
}

void checkSettingAccepted(const std::string& executable, const std::string& scenario, std::vector<std::string> query,
                          const std::string& setting, const std::vector<Assignment>& varied) {
  if (const auto text = settingRejection(executable, std::move(query), varied))
    throw InputError("setting '" + setting + "' is rejected by " + scenario + ": " + *text);
}

BatchRuns runReportBatch(const std::string& tool, const std::string& executable, const std::vector<RunSpec>& runs,
                         const std::string& out, const std::string& runs_dir, int jobs, bool write_runs_csv) {
  makeWritableDirectory(runs_dir);
  PoolOptions pool;
  pool.jobs = jobs;
  pool.progress_prefix = tool;
  BatchRuns batch;
  batch.result = runPool(executable, runs, runs_dir, pool, installStopSignalHandlers(false));
  for (const auto& [name, log] : batch.result.failures)
    std::fprintf(stderr, "%s: run %s failed; see %s\n", tool.c_str(), name.c_str(), log.c_str());
  batch.figures = readAllRunFigures(runs, runs_dir, tool);
  if (write_runs_csv) writeFileAtomically(out + "/runs.csv", sweepCsv(runs, batch.figures));
  return batch;
}

}  // namespace swarm::scenario::batch

#include <swarm/scenario/ranks.hpp>

#include <swarm/common/hash.hpp>
#include <swarm/common/stop.hpp>
#include <swarm/common/types.hpp>
#include <swarm/scenario/config.hpp>
#include <swarm/scenario/outputs.hpp>
#include <swarm/scenario/run.hpp>
#include <swarm/scenario/simulation.hpp>

#include <cstdlib>
#include <cstring>
#include <vector>

extern char** environ;

namespace swarm::scenario {
namespace {

RankLauncher g_launcher = nullptr;      // constant-initialised: set from another file's static initialiser
RankMeetings* g_meetings = nullptr;
bool g_physics_claimed = false;

template <class T>
void put(engine::Bytes& bytes, const T& value) {
  const std::size_t at = bytes.size();
  bytes.resize(at + sizeof(T));
  std::memcpy(bytes.data() + at, &value, sizeof(T));
}

template <class T>
T get(const engine::Bytes& bytes, std::size_t& at, std::size_t end) {
  if (at + sizeof(T) > end) throw ContractError("a rank's meeting record ends early");
  T value;
  std::memcpy(&value, bytes.data() + at, sizeof(T));
  at += sizeof(T);
  return value;
}

}  // namespace

namespace {

struct Decision {
  int failed_rank = -1;  // the first rank that failed of its own
  int exit_code = 0;
  std::string message;
  int mismatch_rank = -1;  // the first rank whose configuration is not rank 0's
  int stop_rank = -1;
  int signal_number = 0;
};

}  // namespace

// Every rank's status to every rank (one allgather), and the same decision everywhere: the first
// rank that failed of its own (before one that only saw a peer fail), else a configuration that is
// not rank 0's, else the first stopped rank's signal.
int RankMeetings::meet(const Status& mine) {
  engine::Bytes& out = sent_;
  engine::Bytes& all = received_;
  std::vector<std::size_t>& offsets = offsets_;
  out.clear();
  put(out, static_cast<std::int32_t>(mine.kind));
  put(out, mine.exit_code);
  put(out, mine.signal_number);
  put(out, mine.fingerprint);
  const std::size_t header = out.size();
  out.resize(header + mine.message.size());
  if (!mine.message.empty()) std::memcpy(out.data() + header, mine.message.data(), mine.message.size());
  exchange_.allgather(out, all, offsets);
  std::vector<Status>& statuses = statuses_;  // buffers kept between meetings: one a period
  statuses.resize(static_cast<std::size_t>(ranks()));
  for (int r = 0; r < ranks(); ++r) {
    std::size_t at = offsets[r];
    Status& s = statuses[r];
    s.kind = static_cast<Status::Kind>(get<std::int32_t>(all, at, offsets[r + 1]));
    s.exit_code = get<std::int32_t>(all, at, offsets[r + 1]);
    s.signal_number = get<std::int32_t>(all, at, offsets[r + 1]);
    s.fingerprint = get<std::uint64_t>(all, at, offsets[r + 1]);
    s.message.assign(reinterpret_cast<const char*>(all.data() + at), offsets[r + 1] - at);
  }
  Decision d;
  for (const Status::Kind kind : {Status::Failed, Status::PeerFailed}) {
    for (int r = 0; r < ranks() && d.failed_rank < 0; ++r)
      if (statuses[r].kind == kind) {
        d.failed_rank = r;
        d.exit_code = statuses[r].exit_code != 0 ? statuses[r].exit_code : 1;
        d.message = statuses[r].message;
      }
  }
  const bool at_start = !started_;
  started_ = true;
  if (d.failed_rank < 0 && at_start)
    for (int r = 1; r < ranks() && d.mismatch_rank < 0; ++r)
      if (statuses[r].fingerprint != statuses[0].fingerprint) d.mismatch_rank = r;
  for (int r = 0; r < ranks() && d.stop_rank < 0; ++r)
    if (statuses[r].kind == Status::Stopped) {
      d.stop_rank = r;
      d.signal_number = statuses[r].signal_number;
    }

  if (d.failed_rank >= 0) {
    over_ = true;
    const std::string text = "rank " + std::to_string(d.failed_rank) + ": " + d.message;
    outcome_ = d.exit_code == 2 ? std::make_exception_ptr(InputError(text)) : std::make_exception_ptr(RankFailure(text));
    return d.failed_rank == rank() ? -1 : -2;  // -1: this rank's own failure decides
  }
  if (d.mismatch_rank >= 0) {
    over_ = true;
    outcome_ = std::make_exception_ptr(InputError(
        "rank " + std::to_string(d.mismatch_rank) +
        " runs another configuration than rank 0: every rank of one run must be given the same command line and files"));
    return -2;
  }
  if (d.stop_rank >= 0) {
    over_ = true;
    stop_rank_ = d.stop_rank;
    return d.signal_number;
  }
  return 0;
}

// A meeting with this rank's stop (signal_number, else the process's stop request, if any); a
// failure decided there is rethrown.
int RankMeetings::meetAndDecide(Status mine, int signal_number) {
  if (signal_number == 0) signal_number = stopRequest().load();
  if (signal_number != 0) {
    mine.kind = Status::Stopped;
    mine.signal_number = signal_number;
  }
  const int decided = meet(mine);
  if (decided < 0) std::rethrow_exception(outcome_);
  return decided;
}

int RankMeetings::start(std::uint64_t config_fingerprint) {
  if (started_ || over_) throw ContractError("RankMeetings::start: the ranks met already");
  Status mine;
  mine.fingerprint = config_fingerprint;
  return meetAndDecide(mine, 0);
}

int RankMeetings::period() {
  if (!started_ || over_) throw ContractError("RankMeetings::period: the run has not started or is over");
  return meetAndDecide(Status{}, 0);
}

int RankMeetings::stopped(int signal_number) {
  if (over_) throw ContractError("RankMeetings::stopped: the run is over");
  return meetAndDecide(Status{}, signal_number);
}

std::exception_ptr RankMeetings::settle(std::exception_ptr error) {
  if (over_) return outcome_ ? outcome_ : error;
  Status mine;
  mine.kind = Status::Failed;
  mine.exit_code = 1;
  try {
    std::rethrow_exception(error);
  } catch (const StopRequested& stop) {
    mine.kind = Status::Stopped;
    mine.exit_code = 0;
    mine.signal_number = stop.signalNumber();
  } catch (const engine::RankFailed& e) {
    mine.kind = Status::PeerFailed;
    mine.message = e.what();
  } catch (const InputError& e) {
    mine.exit_code = 2;
    mine.message = e.what();
  } catch (const ContractError& e) {
    mine.message = std::string("internal error: ") + e.what();
  } catch (const std::exception& e) {
    mine.message = e.what();
  } catch (...) {
    mine.message = "an exception of unknown type";
  }
  const int decided = meet(mine);
  over_ = true;
  if (decided == -1 || decided >= 0) outcome_ = error;  // its own failure first, or a stop: its own exception
  return outcome_;
}

RankMeetings* runMeetings() { return g_meetings; }

engine::StripExchange* claimRunRanks() {
  if (g_meetings == nullptr) return nullptr;
  g_physics_claimed = true;
  return &g_meetings->exchange();
}

void requirePhysicsAcrossRanks(const std::string& plant) {
  if (g_meetings == nullptr || g_physics_claimed) return;
  throw InputError("a run across " + std::to_string(g_meetings->ranks()) +
                   " MPI ranks splits the box2d plant's strips (physics-regions >= ranks); plant '" + plant +
                   "' runs in one process: start it without mpirun");
}

std::uint64_t configFingerprint(const ScenarioConfig& config) {
  const std::string text = formatConfigToml(config);
  return hashBytes(text.data(), text.size());
}

int launcherRankCount() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE"})
    if (const char* value = std::getenv(name); value != nullptr && std::atoi(value) > 1) return std::atoi(value);
  return 1;
}

std::vector<std::string> environmentWithoutLauncher() {
  std::vector<std::string> kept;
  for (char** entry = environ; *entry != nullptr; ++entry) {
    const std::string item(*entry);
    bool launcher = false;
    for (const char* prefix : {"OMPI_", "PMIX_", "PMI_"}) launcher = launcher || item.rfind(prefix, 0) == 0;
    if (!launcher) kept.push_back(item);
  }
  return kept;
}

void setRankLauncher(RankLauncher launcher) { g_launcher = launcher; }

namespace {

// A rank other than 0: the same simulation, no outputs, the same meetings.
int followRun(const ScenarioDefinition& definition, const ScenarioConfig& config, RankMeetings& ranks) {
  validateConfig(config);
  Simulation simulation(config,
                        definition.make_obstacles ? definition.make_obstacles(config) : std::vector<engine::Obstacle>{});
  requirePhysicsAcrossRanks(simulation.model().parts.plant);
  int signal = ranks.start(configFingerprint(config));
  const std::int64_t total_steps = simulation.model().controlPeriods();
  while (signal == 0 && simulation.state().steps < total_steps) {
    try {
      simulation.advance();
    } catch (const StopRequested& stop) {
      return exitCodeForSignal(ranks.stopped(stop.signalNumber()));
    }
    signal = ranks.period();
  }
  return signal != 0 ? exitCodeForSignal(signal) : kExitOk;
}

}  // namespace

int runScenarioOnRanks(const ScenarioDefinition& definition, int argc, char** argv) {
  RankMeetings& ranks = *runMeetings();
  const bool leader = ranks.rank() == 0;
  const std::atomic<int>* stop = installStopSignalHandlers(true);
  std::exception_ptr outcome;
  try {
    const ParsedCommandLine parsed = parseCommandLine(definition, argc, argv);
    if (parsed.exit_now) {  // --help, --version, --print-config: printed once
      const int signal = ranks.start(hashBytes(parsed.printed.data(), parsed.printed.size()));
      if (leader && signal == 0) writeToStdout(parsed.printed);
      return signal != 0 ? exitCodeForSignal(signal) : parsed.exit_code;
    }
    if (!leader) return followRun(definition, parsed.config, ranks);
    const RunResult result = runScenario(definition, parsed.config, stop, std::vector<std::string>(argv + 1, argv + argc));
    return result.interrupted ? exitCodeForSignal(result.signal_number) : kExitOk;
  } catch (...) {
    outcome = ranks.settle(std::current_exception());
  }
  try {
    std::rethrow_exception(outcome);
  } catch (const StopRequested& stop) {
    return exitCodeForSignal(stop.signalNumber());
  } catch (const InputError&) {
    if (leader) return runProgram(definition.name, [&]() -> int { std::rethrow_exception(outcome); });
    return kExitBadInput;
  } catch (...) {
    // Rank 0 reports the run's failure (the first failed rank's, by rank and message); the others
    // stay quiet: it is the same failure.
    if (leader) return runProgram(definition.name, [&]() -> int { std::rethrow_exception(outcome); });
    return kExitRuntimeError;
  }
}

RunRanksScope::RunRanksScope(int& argc, char**& argv) {
  const int count = launcherRankCount();
  if (count <= 1) return;
  if (g_launcher == nullptr)
    throw InputError("started as one of " + std::to_string(count) +
                     " ranks (mpirun), but this program has no MPI: swarmfield was built without it (SWARM_WITH_MPI=OFF, "
                     "or no libopenmpi-dev when it was configured), or this is a program of one's own built against "
                     "the installed package, which runs in one process. Run it without mpirun, or use a scenario "
                     "program of an MPI build");
  exchange_ = g_launcher(argc, argv);
  if (exchange_ == nullptr || exchange_->ranks() <= 1) return;
  meetings_ = std::make_unique<RankMeetings>(*exchange_);
  g_meetings = meetings_.get();
  g_physics_claimed = false;
}

RunRanksScope::~RunRanksScope() {
  g_meetings = nullptr;
  meetings_.reset();
  exchange_.reset();  // the launcher's transport ends with it (MPI_Finalize)
}

}  // namespace swarm::scenario

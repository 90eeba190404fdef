// One run across processes: `mpirun -np R transport ... --physics-regions K` (docs/usage.md, "One
// run across MPI ranks"). Every rank parses the same command line, builds the same Simulation and
// runs every stage of each period itself (estimate, field, targets: the same numbers from the same
// positions), except the physics: the box2d plant gives its strips to the ranks
// (engine::PartitionedWorld across ranks) and gathers every robot's state at the end of a period.
// Rank 0 alone writes the outputs (run.json, metrics, summary, frames).
//
// The ranks meet after setup and after every period (RankMeetings): each brings its status (going
// on, stopped by a signal, failed with its message), so a stop or a failure on any rank ends the run
// on all of them after the same period, and rank 0's run.json names the rank and its message.
// Launched without mpirun, with -np 1, or built without MPI, none of this is active: one process,
// exactly as before.
#pragma once

#include <swarm/engine/strip_exchange.hpp>

#include <cstdint>
#include <exception>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace swarm::scenario {

struct ScenarioConfig;
struct ScenarioDefinition;

// Another rank failed: its rank and message (exit code 1; an InputError is rethrown as one).
class RankFailure : public std::runtime_error {
 public:
  explicit RankFailure(const std::string& message) : std::runtime_error(message) {}
};

class RankMeetings {
 public:
  explicit RankMeetings(engine::StripExchange& exchange) : exchange_(exchange) {}
  int rank() const { return exchange_.rank(); }
  int ranks() const { return exchange_.ranks(); }
  engine::StripExchange& exchange() { return exchange_; }

  // The meeting after setup: every rank must run the same configuration (configFingerprint).
  // Returns the signal a rank was stopped by (0: run), or throws what settle() would.
  int start(std::uint64_t config_fingerprint);
  // The meeting after each period, with this process's stop request. Returns a signal (0: go on).
  int period();
  // This rank abandoned a period at a signal (StopRequested): returns the signal the run stops by.
  int stopped(int signal_number);
  // In a catch block: this rank failed. Meets the others (once: nothing if a meeting already ended
  // the run) and returns what to throw: this rank's exception if it failed first, else the first
  // failed rank's as RankFailure (or InputError) with "rank R: " and its message.
  std::exception_ptr settle(std::exception_ptr error);

  bool over() const { return over_; }   // a meeting ended the run
  int stopRank() const { return stop_rank_; }  // the rank whose signal ended it

 private:
  struct Status {
    enum Kind : std::int32_t { Going = 0, Stopped = 1, PeerFailed = 2, Failed = 3 };
    Kind kind = Going;
    std::int32_t exit_code = 0;  // a failure's: 1 runtime, 2 bad input
    std::int32_t signal_number = 0;
    std::uint64_t fingerprint = 0;  // the meeting after setup
    std::string message;
  };
  int meet(const Status& mine);
  int meetAndDecide(Status mine, int signal_number);

  engine::StripExchange& exchange_;
  bool over_ = false;
  bool started_ = false;
  int stop_rank_ = -1;
  std::exception_ptr outcome_;  // what a failure meeting decided
  engine::Bytes sent_, received_;
  std::vector<std::size_t> offsets_;
  std::vector<Status> statuses_;
};

// The meetings of this process's run across ranks, or null (one process).
RankMeetings* runMeetings();
// The ranks for the box2d plant's strips (null in one process); the run refuses a plant that did
// not take them (requirePhysicsAcrossRanks).
engine::StripExchange* claimRunRanks();
// InputError unless the Simulation just built split its physics over the ranks.
void requirePhysicsAcrossRanks(const std::string& plant);
// A hash of the resolved configuration, the same on ranks given the same command line and files.
std::uint64_t configFingerprint(const ScenarioConfig& config);

// Runs f; across ranks, what it throws is settled with the other ranks first (RankMeetings::settle).
template <class F>
auto settledAcrossRanks(F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (...) {
    if (RankMeetings* ranks = runMeetings(); ranks != nullptr) std::rethrow_exception(ranks->settle(std::current_exception()));
    throw;
  }
}

// Starts the ranks when a launcher (mpirun) started this process as one of several: the MPI
// build's launcher (scenarios/mpi/) initialises MPI and runMeetings() becomes non-null for the
// scope's life; MPI is finalised at its end. A build without MPI refuses (InputError).
class RunRanksScope {
 public:
  RunRanksScope(int& argc, char**& argv);
  ~RunRanksScope();
  RunRanksScope(const RunRanksScope&) = delete;
  RunRanksScope& operator=(const RunRanksScope&) = delete;
  RankMeetings* meetings() { return meetings_.get(); }

 private:
  std::unique_ptr<engine::StripExchange> exchange_;
  std::unique_ptr<RankMeetings> meetings_;
};

// main() of a scenario program on one of the ranks (runScenarioMain calls it while runMeetings() is
// set): rank 0 runs runScenario (every output), the others the same simulation without outputs.
// Every rank returns the run's exit code; only rank 0 prints (a failure names the rank it came from).
int runScenarioOnRanks(const ScenarioDefinition& definition, int argc, char** argv);

// The ranks a launcher says this process is one of (OMPI_COMM_WORLD_SIZE, PMI_SIZE), 1 if none.
int launcherRankCount();
// This process's environment ("NAME=value" entries) without the launcher's variables (OMPI_*,
// PMIX_*, PMI_*): the scenario processes a batch tool under mpirun starts get it, so that each is a
// run of its own, not a rank of the batch's job.
std::vector<std::string> environmentWithoutLauncher();

using RankLauncher = std::unique_ptr<engine::StripExchange> (*)(int& argc, char**& argv);
// Set at start-up by the MPI build (scenarios/mpi/mpi_ranks.cpp, linked into the scenario programs).
void setRankLauncher(RankLauncher launcher);

}  // namespace swarm::scenario

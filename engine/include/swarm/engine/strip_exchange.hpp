// The processes (ranks) of one run, as PartitionedWorld sees them: each rank steps a contiguous
// block of the strips, and what crosses the cuts between ranks travels through this interface.
// The engine names no transport: the scenario layer implements it with MPI (scenarios/mpi/), the
// engine's tests with threads of one process. Every call is collective: all ranks make the same
// calls in the same order.
#pragma once

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace swarm::engine {

using Bytes = std::vector<std::byte>;

class StripExchange {
 public:
  virtual ~StripExchange() = default;
  virtual int rank() const = 0;   // 0 .. ranks() - 1
  virtual int ranks() const = 0;  // >= 1

  // Sends send[i] to rank peers[i] and stores in received[i] what peers[i] sent to this rank
  // (empty buffers too). Each peer names this rank among its own peers.
  virtual void exchange(const std::vector<int>& peers, const std::vector<Bytes>& send, std::vector<Bytes>& received) = 0;
  // Element-wise sum over all ranks, in place. Integers, so exact and the same in any order.
  virtual void sum(std::vector<std::int64_t>& values) = 0;
  // Every rank's bytes in rank order: all holds them back to back, rank r's from offsets[r] to
  // offsets[r + 1] (ranks() + 1 entries).
  virtual void allgather(const Bytes& mine, Bytes& all, std::vector<std::size_t>& offsets) = 0;
};

// Thrown by a collective call of PartitionedWorld on every rank but the one that failed (that
// one throws its own exception), so that the run stops on all ranks at the same point.
class RankFailed : public std::runtime_error {
 public:
  explicit RankFailed(int rank)
      : std::runtime_error("rank " + std::to_string(rank) + " failed in the physics (it reports its own error)"),
        rank_(rank) {}
  int failedRank() const { return rank_; }

 private:
  int rank_;
};

}  // namespace swarm::engine

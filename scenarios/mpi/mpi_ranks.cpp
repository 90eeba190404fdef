// The MPI transport of a run across ranks (ranks.hpp): engine::StripExchange over MPI_COMM_WORLD
// (a duplicate, errors returned, not fatal). Linked into the scenario programs when built with
// SWARM_WITH_MPI; it registers itself as the rank launcher before main runs. Only the thread
// that calls the run loop calls MPI (MPI_THREAD_FUNNELED: the pool's threads never do).
#include <swarm/scenario/ranks.hpp>

#include <mpi.h>

#include <climits>
#include <string>
#include <vector>

namespace swarm::scenario {
namespace {

void check(int code, const char* call) {
  if (code == MPI_SUCCESS) return;
  char text[MPI_MAX_ERROR_STRING] = {};
  int length = 0;
  MPI_Error_string(code, text, &length);
  throw std::runtime_error(std::string(call) + " failed: " + std::string(text, static_cast<std::size_t>(length)));
}

int countOf(std::size_t bytes, const char* what) {
  if (bytes > static_cast<std::size_t>(INT_MAX))
    throw std::runtime_error(std::string(what) + " of " + std::to_string(bytes) +
                             " bytes: more than MPI's int counts allow (2 GiB)");
  return static_cast<int>(bytes);
}

constexpr int kHaloTag = 27;

class MpiRanks final : public engine::StripExchange {
 public:
  MpiRanks() {
    check(MPI_Comm_dup(MPI_COMM_WORLD, &comm_), "MPI_Comm_dup");
    check(MPI_Comm_set_errhandler(comm_, MPI_ERRORS_RETURN), "MPI_Comm_set_errhandler");
    check(MPI_Comm_rank(comm_, &rank_), "MPI_Comm_rank");
    check(MPI_Comm_size(comm_, &ranks_), "MPI_Comm_size");
  }
  ~MpiRanks() override {
    MPI_Comm_free(&comm_);
    MPI_Finalize();
  }

  int rank() const override { return rank_; }
  int ranks() const override { return ranks_; }

  void exchange(const std::vector<int>& peers, const std::vector<engine::Bytes>& send,
                std::vector<engine::Bytes>& received) override {
    requests_.resize(peers.size());
    for (std::size_t i = 0; i < peers.size(); ++i)
      check(MPI_Isend(send[i].data(), countOf(send[i].size(), "a halo message"), MPI_BYTE, peers[i], kHaloTag, comm_,
                      &requests_[i]),
            "MPI_Isend");
    received.resize(peers.size());
    for (std::size_t i = 0; i < peers.size(); ++i) {
      MPI_Status status;
      check(MPI_Probe(peers[i], kHaloTag, comm_, &status), "MPI_Probe");
      int count = 0;
      check(MPI_Get_count(&status, MPI_BYTE, &count), "MPI_Get_count");
      received[i].resize(static_cast<std::size_t>(count));
      check(MPI_Recv(received[i].data(), count, MPI_BYTE, peers[i], kHaloTag, comm_, MPI_STATUS_IGNORE), "MPI_Recv");
    }
    check(MPI_Waitall(static_cast<int>(requests_.size()), requests_.data(), MPI_STATUSES_IGNORE), "MPI_Waitall");
  }

  void sum(std::vector<std::int64_t>& values) override {
    check(MPI_Allreduce(MPI_IN_PLACE, values.data(), countOf(values.size(), "a sum"), MPI_INT64_T, MPI_SUM, comm_),
          "MPI_Allreduce");
  }

  void allgather(const engine::Bytes& mine, engine::Bytes& all, std::vector<std::size_t>& offsets) override {
    const int my_count = countOf(mine.size(), "a gather");
    counts_.resize(static_cast<std::size_t>(ranks_));
    check(MPI_Allgather(&my_count, 1, MPI_INT, counts_.data(), 1, MPI_INT, comm_), "MPI_Allgather");
    displacements_.resize(static_cast<std::size_t>(ranks_));
    offsets.assign(1, 0);
    for (int r = 0; r < ranks_; ++r) {
      displacements_[r] = countOf(offsets.back(), "a gather");
      offsets.push_back(offsets.back() + static_cast<std::size_t>(counts_[r]));
    }
    all.resize(offsets.back());
    countOf(offsets.back(), "a gather");
    check(MPI_Allgatherv(mine.data(), my_count, MPI_BYTE, all.data(), counts_.data(), displacements_.data(), MPI_BYTE,
                         comm_),
          "MPI_Allgatherv");
  }

 private:
  MPI_Comm comm_ = MPI_COMM_NULL;
  int rank_ = 0, ranks_ = 1;
  std::vector<MPI_Request> requests_;
  std::vector<int> counts_, displacements_;
};

std::unique_ptr<engine::StripExchange> startMpiRanks(int& argc, char**& argv) {
  int provided = 0;
  check(MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided), "MPI_Init_thread");
  return std::make_unique<MpiRanks>();
}

[[maybe_unused]] const bool registered = [] {
  setRankLauncher(&startMpiRanks);
  return true;
}();

}  // namespace
}  // namespace swarm::scenario

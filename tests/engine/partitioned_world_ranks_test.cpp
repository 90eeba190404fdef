// PartitionedWorld across ranks (docs/engine.md, "Strips across ranks"): the ranks are threads of
// this process here, linked by an in-memory StripExchange, each with its own world holding its
// block of strips; the MPI transport is tested end to end by tests/scenarios/mpi_run_test.sh.
#include "engine_test_support.hpp"

#include <swarm/common/hash.hpp>
#include <swarm/common/parallel.hpp>
#include <swarm/engine/partitioned_world.hpp>
#include <swarm/engine/strip_exchange.hpp>

#include <gtest/gtest.h>

#include <barrier>
#include <cstdio>
#include <exception>
#include <functional>
#include <thread>

#include "../common/thread_count_guard.hpp"

namespace swarm::engine {
namespace {

using testing::sameRobots;
using testing::velocitiesToward;

// R ranks as threads: every call is a rendezvous of all of them (std::barrier), the data passed
// through shared slots.
class LoopbackHub {
 public:
  explicit LoopbackHub(int ranks)
      : ranks_(ranks), barrier_(ranks), mail_(ranks, std::vector<Bytes>(ranks)), sums_(ranks), gathered_(ranks) {}
  int ranks() const { return ranks_; }
  void meet() { barrier_.arrive_and_wait(); }
  std::vector<std::vector<Bytes>>& mail() { return mail_; }  // [from][to]
  std::vector<std::vector<std::int64_t>>& sums() { return sums_; }
  std::vector<Bytes>& gathered() { return gathered_; }

 private:
  int ranks_;
  std::barrier<> barrier_;
  std::vector<std::vector<Bytes>> mail_;
  std::vector<std::vector<std::int64_t>> sums_;
  std::vector<Bytes> gathered_;
};

class LoopbackRank final : public StripExchange {
 public:
  LoopbackRank(LoopbackHub& hub, int rank) : hub_(hub), rank_(rank) {}
  int rank() const override { return rank_; }
  int ranks() const override { return hub_.ranks(); }
  void exchange(const std::vector<int>& peers, const std::vector<Bytes>& send, std::vector<Bytes>& received) override {
    for (std::size_t i = 0; i < peers.size(); ++i) hub_.mail()[rank_][peers[i]] = send[i];
    hub_.meet();
    received.resize(peers.size());
    for (std::size_t i = 0; i < peers.size(); ++i) received[i] = hub_.mail()[peers[i]][rank_];
    hub_.meet();
  }
  void sum(std::vector<std::int64_t>& values) override {
    hub_.sums()[rank_] = values;
    hub_.meet();
    for (std::size_t j = 0; j < values.size(); ++j) {
      values[j] = 0;
      for (int r = 0; r < ranks(); ++r) values[j] += hub_.sums()[r].at(j);
    }
    hub_.meet();
  }
  void allgather(const Bytes& mine, Bytes& all, std::vector<std::size_t>& offsets) override {
    hub_.gathered()[rank_] = mine;
    hub_.meet();
    all.clear();
    offsets.assign(1, 0);
    for (int r = 0; r < ranks(); ++r) {
      all.insert(all.end(), hub_.gathered()[r].begin(), hub_.gathered()[r].end());
      offsets.push_back(all.size());
    }
    hub_.meet();
  }

 private:
  LoopbackHub& hub_;
  int rank_;
};

// What a run left: every robot's state, the contacts, the partition's figures, and where it threw.
struct RankResult {
  std::uint64_t hash = 0;
  ContactStats contacts;
  PartitionStats stats;
  std::exception_ptr error;
  std::int64_t failed_at_substep = -1;
};

struct StripRun {
  WorldDescription description;
  PointArray start;
  int regions = 4;
  int periods = 60;
  int substeps = 4;         // per period, as the plant: targets once a period, the tracker every substep
  int fail_rank = -1;       // this rank notes a failure before substep fail_substep
  std::int64_t fail_substep = 0;
};

// The box2d plant's loop on one rank (ranks == nullptr: the strips on threads): velocity targets
// toward the left wall's middle once a period (the counts drift, the cuts rebalance), the PD
// tracker with a derivative term (its state is carried across ranks), synchronise each period.
RankResult runRank(const StripRun& setup, StripExchange* ranks) {
  RankResult result;
  const int n = static_cast<int>(setup.description.robots.size());
  PartitionOptions options;
  options.regions = setup.regions;
  options.ranks = ranks;
  PartitionedWorld world(setup.description, setup.start, 4, options);
  control::PdTrackerState tracker;
  tracker.reset(n);
  world.carryAcrossRanks(&tracker.previous_error_m_per_s);
  const control::PdGains gains{20.0, 0.3};
  const ScalarArray mass = ScalarArray::Constant(n, 0.01);
  const ScalarArray max_force = ScalarArray::Constant(n, 0.1);
  PointArray v_ref(n, 2), forces(n, 2);
  std::int64_t substep = 0;
  try {
    for (int p = 0; p < setup.periods; ++p) {
      velocitiesToward(world.positions(), {0.1, 0.5}, 0.3, 0.05, v_ref);
      for (int s = 0; s < setup.substeps; ++s, ++substep) {
        control::computeTrackerForces(gains, mass, max_force, v_ref, world.velocities(), 0.002, tracker, forces);
        if (ranks != nullptr && ranks->rank() == setup.fail_rank && substep == setup.fail_substep)
          world.noteLocalFailure(std::make_exception_ptr(std::runtime_error("injected on rank " + std::to_string(setup.fail_rank))));
        world.step(forces, 0.002, 1);
      }
      world.synchronise();
    }
  } catch (...) {
    result.error = std::current_exception();
    result.failed_at_substep = substep;
    return result;
  }
  PointArray state(n, 4);
  state << world.positions(), world.velocities();
  result.hash = hashArray(state);
  result.contacts = world.contacts();
  result.stats = world.stats();
  return result;
}

std::vector<RankResult> runOnRanks(const StripRun& setup, int ranks) {
  LoopbackHub hub(ranks);
  std::vector<RankResult> results(ranks);
  std::vector<std::thread> threads;
  for (int r = 0; r < ranks; ++r)
    threads.emplace_back([&, r] {
      LoopbackRank link(hub, r);
      results[r] = runRank(setup, &link);
    });
  for (auto& t : threads) t.join();
  return results;
}

StripRun crowd(int n) {
  StripRun setup;
  setup.description = sameRobots(n, 0.005, 0.01);
  setup.description.noise.sigma_m2_per_s = 1e-4;
  Rng rng(12);
  setup.start = sampleRobotPositions(setup.description, {}, rng);
  return setup;
}

// Strips on 2, 3 and 4 ranks give the run of the same strips on threads, bit for bit: positions,
// velocities, contacts (pairs across a rank's cut included), migrations and rebalances.
TEST(PartitionedWorldRanks, SameRunAsTheSameStripsOnThreads) {
  test::ThreadCountGuard threads;
  threads.set(1);  // the pool is one per process: each rank-thread runs its strips itself
  const StripRun setup = crowd(600);
  const RankResult reference = runRank(setup, nullptr);
  ASSERT_FALSE(reference.error);
  std::printf("4 strips on threads: %lld migrations, %lld rebalances, %d touching pairs\n",
              static_cast<long long>(reference.stats.migrations), static_cast<long long>(reference.stats.rebalances),
              reference.contacts.touching_pairs);
  EXPECT_GT(reference.stats.migrations, 50);
  EXPECT_GE(reference.stats.rebalances, 1);
  EXPECT_GT(reference.contacts.touching_pairs, 10);
  for (int ranks : {2, 3, 4}) {
    const std::vector<RankResult> results = runOnRanks(setup, ranks);
    for (int r = 0; r < ranks; ++r) {
      const RankResult& got = results[r];
      ASSERT_FALSE(got.error) << ranks << " ranks, rank " << r;
      EXPECT_EQ(got.hash, reference.hash) << ranks << " ranks, rank " << r;
      EXPECT_EQ(got.contacts.touching_pairs, reference.contacts.touching_pairs) << ranks << " ranks, rank " << r;
      EXPECT_EQ(got.contacts.max_penetration_m, reference.contacts.max_penetration_m) << ranks << " ranks, rank " << r;
      EXPECT_EQ(got.stats.migrations, reference.stats.migrations) << ranks << " ranks, rank " << r;
      EXPECT_EQ(got.stats.rebalances, reference.stats.rebalances) << ranks << " ranks, rank " << r;
      EXPECT_EQ(got.stats.rebalance_moves, reference.stats.rebalance_moves) << ranks << " ranks, rank " << r;
      EXPECT_EQ(got.stats.ghost_substeps, reference.stats.ghost_substeps) << ranks << " ranks, rank " << r;
      EXPECT_EQ(got.stats.cuts_m, reference.stats.cuts_m) << ranks << " ranks, rank " << r;
      // Every rank knows every rank's traffic; each sent ghosts and migrants to a neighbour.
      ASSERT_EQ(got.stats.rank_traffic.size(), static_cast<std::size_t>(ranks));
      for (int other = 0; other < ranks; ++other) {
        EXPECT_EQ(got.stats.rank_traffic[other].halo_bytes, results[other].stats.rank_traffic[other].halo_bytes);
        EXPECT_GT(got.stats.rank_traffic[other].halo_bytes, 0) << ranks << " ranks, rank " << other;
      }
    }
  }
}

// Without the derivative state carried with a migrant its new owner would use its own stale row:
// the run changes (so the carried row is what keeps the test above equal).
TEST(PartitionedWorldRanks, TheTrackerStateTravelsWithAMigrant) {
  test::ThreadCountGuard threads;
  threads.set(1);
  const StripRun setup = crowd(600);
  const RankResult reference = runRank(setup, nullptr);
  LoopbackHub hub(2);
  std::vector<std::uint64_t> hashes(2);
  std::vector<std::thread> ranks;
  for (int r = 0; r < 2; ++r)
    ranks.emplace_back([&, r] {
      LoopbackRank link(hub, r);
      const int n = static_cast<int>(setup.description.robots.size());
      PartitionOptions options;
      options.regions = setup.regions;
      options.ranks = &link;
      PartitionedWorld world(setup.description, setup.start, 4, options);  // nothing carried
      control::PdTrackerState tracker;
      tracker.reset(n);
      const ScalarArray mass = ScalarArray::Constant(n, 0.01), max_force = ScalarArray::Constant(n, 0.1);
      PointArray v_ref(n, 2), forces(n, 2);
      for (int p = 0; p < setup.periods; ++p) {
        velocitiesToward(world.positions(), {0.1, 0.5}, 0.3, 0.05, v_ref);
        for (int s = 0; s < setup.substeps; ++s) {
          control::computeTrackerForces({20.0, 0.3}, mass, max_force, v_ref, world.velocities(), 0.002, tracker, forces);
          world.step(forces, 0.002, 1);
        }
        world.synchronise();
      }
      PointArray state(n, 4);
      state << world.positions(), world.velocities();
      hashes[r] = hashArray(state);
    });
  for (auto& t : ranks) t.join();
  EXPECT_EQ(hashes[0], hashes[1]);  // still the same on both ranks
  EXPECT_NE(hashes[0], reference.hash);
}

// A failure on one rank mid-period stops every rank in the same substep: that rank with its own
// exception, the others with RankFailed naming it. No rank is left waiting.
TEST(PartitionedWorldRanks, AFailureOnOneRankStopsEveryRankAtTheSameSubstep) {
  test::ThreadCountGuard threads;
  threads.set(1);
  StripRun setup = crowd(300);
  setup.periods = 10;
  setup.fail_rank = 1;
  setup.fail_substep = 13;  // mid-period: after the tracker, before the physics
  const std::vector<RankResult> results = runOnRanks(setup, 3);
  for (int r = 0; r < 3; ++r) {
    ASSERT_TRUE(results[r].error) << "rank " << r << " did not stop";
    EXPECT_EQ(results[r].failed_at_substep, 13) << "rank " << r;
    try {
      std::rethrow_exception(results[r].error);
    } catch (const RankFailed& e) {
      EXPECT_NE(r, 1);
      EXPECT_EQ(e.failedRank(), 1);
      EXPECT_NE(std::string(e.what()).find("rank 1"), std::string::npos) << e.what();
    } catch (const std::runtime_error& e) {
      EXPECT_EQ(r, 1);
      EXPECT_STREQ(e.what(), "injected on rank 1");
    }
  }
}

TEST(PartitionedWorldRanks, EachRankNeedsAStrip) {
  test::ThreadCountGuard threads;
  threads.set(1);
  const StripRun setup = crowd(100);
  LoopbackHub hub(3);
  LoopbackRank link(hub, 0);  // construction checks before any call
  PartitionOptions options;
  options.regions = 2;
  options.ranks = &link;
  try {
    PartitionedWorld world(setup.description, setup.start, 1, options);
    ADD_FAILURE() << "2 strips on 3 ranks accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("physics-regions = 2 across 3 ranks"), std::string::npos) << e.what();
  }
  options.regions = 3;
  PartitionedWorld world(setup.description, setup.start, 1, options);
  EXPECT_TRUE(world.regionIsLocal(0));
  EXPECT_FALSE(world.regionIsLocal(1));
  EXPECT_EQ(world.ranks(), 3);
}

}  // namespace
}  // namespace swarm::engine

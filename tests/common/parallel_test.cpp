#include <swarm/common/parallel.hpp>

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace swarm {
namespace {

TEST(ThreadPoolTest, RunsEveryChunkOnceAndRethrowsTheLowestThrowingChunk) {
  for (const int threads : {1, 2, 4}) {
    ThreadPool pool(threads);
    std::vector<int> hits(1000, 0);
    for (int rep = 0; rep < 20; ++rep) pool.run(1000, [&](int c) { ++hits[static_cast<std::size_t>(c)]; });
    for (const int h : hits) EXPECT_EQ(h, 20);
    for (int rep = 0; rep < 10; ++rep) {
      try {
        pool.run(64, [](int c) {
          if (c % 10 == 7) throw std::runtime_error(std::to_string(c));
        });
        ADD_FAILURE() << "no exception";
      } catch (const std::runtime_error& e) {
        EXPECT_STREQ(e.what(), "7");
      }
    }
    pool.run(0, [](int) { ADD_FAILURE(); });
  }
  EXPECT_EQ(chunkCount(4096, 4096, 8), 1);
  EXPECT_EQ(chunkCount(4097, 4096, 8), 2);
  EXPECT_EQ(chunkCount(1 << 30, 4096, 8), 8);
}

// A batch of simulations runs on the pool and each uses the pool inside: the inner run() goes on
// the calling thread, chunk by chunk, and finishes (without the rule, two threads deadlock or share a job).
TEST(ThreadPoolTest, ARunInsideAChunkRunsItsChunksInOrderOnTheCallingThread) {
  for (const int threads : {1, 2, 4}) {
    ThreadPool pool(threads);
    std::vector<std::vector<int>> order(8);
    std::vector<std::thread::id> outer(8), inner(8 * 16);
    for (int rep = 0; rep < 20; ++rep) {
      for (auto& o : order) o.clear();
      pool.run(8, [&](int c) {
        outer[static_cast<std::size_t>(c)] = std::this_thread::get_id();
        pool.run(16, [&](int k) {
          order[static_cast<std::size_t>(c)].push_back(k);
          inner[static_cast<std::size_t>(c * 16 + k)] = std::this_thread::get_id();
        });
      });
      for (int c = 0; c < 8; ++c) {
        ASSERT_EQ(order[static_cast<std::size_t>(c)].size(), 16u);
        for (int k = 0; k < 16; ++k) {
          EXPECT_EQ(order[static_cast<std::size_t>(c)][static_cast<std::size_t>(k)], k);
          EXPECT_EQ(inner[static_cast<std::size_t>(c * 16 + k)], outer[static_cast<std::size_t>(c)]);
        }
      }
    }
    // Outside a chunk again, a run spreads over the pool as before.
    std::vector<int> hits(64, 0);
    pool.run(64, [&](int c) { ++hits[static_cast<std::size_t>(c)]; });
    for (const int h : hits) EXPECT_EQ(h, 1);
  }
}

}  // namespace
}  // namespace swarm

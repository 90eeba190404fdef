#include <swarm/common/parallel.hpp>

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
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

}  // namespace
}  // namespace swarm

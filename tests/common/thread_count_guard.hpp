// Test support: restores the default pool's thread count when a test that changes it ends, also
// when an assertion returns early, so no test leaves the process-wide pool changed for the next.
//   ThreadCountGuard threads;          // remembers the count
//   threads.set(3);                    // setDefaultThreadCount(3)
#pragma once

#include <swarm/common/parallel.hpp>

namespace swarm::test {

class ThreadCountGuard {
 public:
  ThreadCountGuard() : saved_(defaultThreadCount()) {}
  ~ThreadCountGuard() { setDefaultThreadCount(saved_); }
  ThreadCountGuard(const ThreadCountGuard&) = delete;
  ThreadCountGuard& operator=(const ThreadCountGuard&) = delete;

  void set(int threads) { setDefaultThreadCount(threads); }
  int saved() const { return saved_; }

 private:
  int saved_;
};

}  // namespace swarm::test

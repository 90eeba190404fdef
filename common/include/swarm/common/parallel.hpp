// A small persistent thread pool with a parallel-for over a FIXED number of chunks.
//
// Determinism rule: callers choose the chunking from the problem size only (never from the
// thread count), every chunk writes only its own outputs, and any reduction over chunks is done
// afterwards in chunk order. Then the result is bitwise identical for 1, 2 or 64 threads: the
// pool only decides which thread runs which chunk, never what a chunk computes.
//
// Header-only, standard library only (std::thread), so swarm_control still depends on Eigen alone.
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <exception>
#include <memory>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

namespace swarm {

class ThreadPool {
 public:
  // threads: total threads that run chunks, the calling thread included (>= 1).
  explicit ThreadPool(int threads) : threads_(std::max(1, threads)) {
    workers_.reserve(static_cast<std::size_t>(threads_ - 1));
    for (int t = 1; t < threads_; ++t) workers_.emplace_back([this] { workerLoop(); });
  }
  ~ThreadPool() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
      stop_flag_.store(true, std::memory_order_release);
    }
    wake_.notify_all();
    for (auto& w : workers_) w.join();
  }
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int threads() const { return threads_; }

  // Runs f(chunk) for every chunk in [0, chunks) and returns when all are done. The caller runs
  // chunks too. If chunks throw, the exception of the lowest-numbered throwing chunk is rethrown
  // (the same one whatever the thread count). A run() from inside a chunk of any pool (a batch of
  // simulations stepped on the pool, each using it inside) runs its chunks on the calling thread,
  // in order: the chunks, and so the result, are the same. Allocates nothing.
  template <class F>
  void run(int chunks, F&& f) {
    if (chunks <= 0) return;
    if (chunks == 1 || threads_ == 1 || insideChunk()) {
      // Same semantics (lowest throwing chunk wins) without any synchronisation.
      std::exception_ptr first;
      for (int c = 0; c < chunks; ++c) {
        try {
          f(c);
        } catch (...) {
          if (!first) first = std::current_exception();
        }
      }
      if (first) std::rethrow_exception(first);
      return;
    }
    using Fn = std::remove_reference_t<F>;
    Job job;
    job.context = const_cast<void*>(static_cast<const void*>(&f));
    job.call = [](void* ctx, int c) { (*static_cast<Fn*>(ctx))(c); };
    job.chunks = chunks;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      job_ = &job;
      ++generation_;
    }
    wake_.notify_all();
    work(job);
    spinUntil([&job] { return job.complete.load(std::memory_order_acquire); });
    {
      // Wait until every worker that joined this job has left it, so `job` may die.
      std::unique_lock<std::mutex> lock(mutex_);
      done_.wait(lock, [&] { return job.finished == job.chunks && job.inside == 0; });
      job_ = nullptr;
    }
    if (job.error) std::rethrow_exception(job.error);
  }

 private:
  struct Job {
    void* context = nullptr;
    void (*call)(void*, int) = nullptr;
    int chunks = 0;
    std::atomic<int> next{0};
    int finished = 0;  // guarded by mutex_
    int inside = 0;    // workers currently inside work(); guarded by mutex_
    int error_chunk = -1;
    std::exception_ptr error;  // of the lowest throwing chunk; guarded by mutex_
    std::atomic<bool> complete{false};  // finished == chunks && inside == 0, set under mutex_
  };

  // Parallel runs come in bursts (a consensus round makes one per column block, plus one), and a
  // sleeping thread takes a futex wake-up of tens of microseconds to start: both sides first poll
  // for up to kSpin.
  static constexpr std::chrono::microseconds kSpin{50};
  template <class Ready>
  static void spinUntil(Ready&& ready) {
    const auto until = std::chrono::steady_clock::now() + kSpin;
    for (int i = 1;; ++i) {
      if (ready()) return;
#if defined(__x86_64__) || defined(__i386__)
      __builtin_ia32_pause();
#endif
      if (i % 64 == 0 && std::chrono::steady_clock::now() > until) return;
    }
  }

  // Whether this thread is running a chunk that a pool handed out (set by work()).
  static bool& insideChunk() {
    thread_local bool inside = false;
    return inside;
  }

  void work(Job& job) {
    int done_here = 0;
    for (;;) {
      const int c = job.next.fetch_add(1, std::memory_order_relaxed);
      if (c >= job.chunks) break;
      try {
        insideChunk() = true;
        job.call(job.context, c);
        insideChunk() = false;
      } catch (...) {
        insideChunk() = false;
        std::lock_guard<std::mutex> lock(mutex_);
        if (job.error_chunk < 0 || c < job.error_chunk) {
          job.error_chunk = c;
          job.error = std::current_exception();
        }
      }
      ++done_here;
    }
    if (done_here > 0) {
      std::lock_guard<std::mutex> lock(mutex_);
      job.finished += done_here;
      if (job.finished == job.chunks && job.inside == 0) job.complete.store(true, std::memory_order_release);
    }
  }

  void workerLoop() {
    unsigned long long seen = 0;
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      lock.unlock();
      spinUntil([&] { return generation_.load(std::memory_order_acquire) != seen || stop_flag_.load(std::memory_order_acquire); });
      lock.lock();
      wake_.wait(lock, [&] { return stop_ || (job_ != nullptr && generation_ != seen); });
      if (stop_) return;
      seen = generation_;
      Job& job = *job_;
      ++job.inside;
      lock.unlock();
      work(job);
      lock.lock();
      --job.inside;
      if (job.finished == job.chunks && job.inside == 0) {
        job.complete.store(true, std::memory_order_release);
        done_.notify_all();
      }
    }
  }

  int threads_;
  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::condition_variable done_;
  Job* job_ = nullptr;
  std::atomic<unsigned long long> generation_{0};  // written under mutex_, polled without it
  bool stop_ = false;
  std::atomic<bool> stop_flag_{false};  // stop_, for the poll
};

namespace detail {
inline int defaultThreadCount() {
  if (const char* env = std::getenv("SWARM_THREADS")) {
    const int n = std::atoi(env);
    if (n >= 1) return std::min(n, 256);
  }
  const unsigned hw = std::thread::hardware_concurrency();
  return hw == 0 ? 1 : static_cast<int>(std::min(hw, 64u));
}
inline std::unique_ptr<ThreadPool>& defaultPoolSlot() {
  static std::unique_ptr<ThreadPool> pool;
  return pool;
}
inline std::mutex& defaultPoolMutex() {
  static std::mutex m;
  return m;
}
}  // namespace detail

// The process-wide pool used by the KDE and PointWorld: SWARM_THREADS (env) threads, else the
// hardware's. Results never depend on it (see the determinism rule above).
inline ThreadPool& defaultThreadPool() {
  std::lock_guard<std::mutex> lock(detail::defaultPoolMutex());
  auto& slot = detail::defaultPoolSlot();
  if (!slot) slot = std::make_unique<ThreadPool>(detail::defaultThreadCount());
  return *slot;
}

// Replaces the default pool (threads >= 1). Call only while no parallel work is running.
inline void setDefaultThreadCount(int threads) {
  std::lock_guard<std::mutex> lock(detail::defaultPoolMutex());
  auto& slot = detail::defaultPoolSlot();
  slot.reset();
  slot = std::make_unique<ThreadPool>(std::max(1, threads));
}

inline int defaultThreadCount() { return defaultThreadPool().threads(); }

// ceil(n / per_chunk) chunks, at least 1 and at most max_chunks: a function of n only.
inline int chunkCount(long long n, long long per_chunk, int max_chunks) {
  if (n <= per_chunk) return 1;
  const long long c = (n + per_chunk - 1) / per_chunk;
  return static_cast<int>(std::min<long long>(c, max_chunks));
}

}  // namespace swarm

// The process's stop request, shared by every layer. A signal handler (scenarios/run.cpp) stores
// the signal's number; long phases anywhere (placement, target building, the KDE, the video pipe)
// poll it and throw StopRequested, so a run stops within about a second wherever it is, without
// the engine or control depending on the scenario layer.
#pragma once

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <string>

namespace swarm {

// 0 until a stop is requested, then the number of the signal that asked (SIGINT, SIGTERM, SIGHUP).
// Lock-free, so a signal handler may store into it.
inline std::atomic<int>& stopRequest() {
  static std::atomic<int> signal_number{0};  // constant-initialised: no guard, safe from a handler
  return signal_number;
}

inline bool stopRequested() { return stopRequest().load(std::memory_order_relaxed) != 0; }

// Thrown by a long phase that saw the stop request; `phase` says where it stopped.
class StopRequested : public std::runtime_error {
 public:
  StopRequested(int signal_number, const std::string& phase)
      : std::runtime_error("stopped by signal " + std::to_string(signal_number) + " during " + phase),
        signal_number_(signal_number),
        phase_(phase) {}
  int signalNumber() const { return signal_number_; }
  const std::string& phase() const { return phase_; }

 private:
  int signal_number_;
  std::string phase_;
};

// Throws StopRequested if a stop was requested. Cheap (one relaxed load): call it every few
// thousand iterations of a loop that can run for seconds.
inline void throwIfStopRequested(const char* phase) {
  if (const int s = stopRequest().load(std::memory_order_relaxed); s != 0) throw StopRequested(s, phase);
}

// A phase that may be long (an estimate, a build) asks due() every few thousand iterations: true
// once a stop is requested and the phase has run for the grace time. A short phase (an ordinary
// control period) so completes and the run stops at its end with consistent figures; a long one
// stops within about the grace time. Thread-safe: chunks on a pool may share one.
class PhaseStopCheck {
 public:
  explicit PhaseStopCheck(const char* phase, double grace_s = 0.25)
      : phase_(phase),
        start_(std::chrono::steady_clock::now()),
        grace_(std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(grace_s))) {}
  bool due() const { return stopRequested() && std::chrono::steady_clock::now() - start_ >= grace_; }
  void throwIfDue() const {
    if (due()) throwIfStopRequested(phase_);
  }
  const char* phase() const { return phase_; }

 private:
  const char* phase_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::duration grace_;
};

}  // namespace swarm

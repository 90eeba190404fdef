#include "alloc_counter.hpp"

#include <atomic>
#include <cstdlib>
#include <new>

namespace {
std::atomic<std::size_t> g_allocations{0};
}

namespace swarm::test {
std::size_t allocationCount() { return g_allocations.load(); }
}  // namespace swarm::test

// std containers and strings allocate through these. Eigen's dynamic matrices call malloc
// directly, so the tests also check that output buffers keep their address (Eigen only
// reallocates when a size changes, and the code under test builds no Eigen temporaries).
void* operator new(std::size_t size) {
  ++g_allocations;
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

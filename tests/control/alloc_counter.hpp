// Counts heap allocations made through operator new in this test binary, so that tests can
// check that a hot-path function allocates nothing once warmed up.
#pragma once

#include <cstddef>

namespace swarm::test {

std::size_t allocationCount();

// Allocations made while `fn` runs.
template <class Fn>
std::size_t countAllocations(Fn&& fn) {
  const std::size_t before = allocationCount();
  fn();
  return allocationCount() - before;
}

}  // namespace swarm::test

// Linked into every test executable (tests/CMakeLists.txt). A test that changes the default
// pool's thread count must put it back (test::ThreadCountGuard): the tests after it in the same
// process would otherwise run with another count than SWARM_THREADS or the hardware gives, and a
// thread-count bug could hide or appear depending on the order. A test that leaves it changed
// fails here, by name, and the count is restored for the next test.
#include <swarm/common/parallel.hpp>

#include <gtest/gtest.h>

namespace {

class ThreadCountIsRestored final : public ::testing::EmptyTestEventListener {
  void OnTestEnd(const ::testing::TestInfo& test) override {
    const auto& pool = swarm::detail::defaultPoolSlot();  // not created here if no test made it
    const int expected = swarm::detail::defaultThreadCount();
    if (!pool || pool->threads() == expected) return;
    const int left = pool->threads();
    swarm::setDefaultThreadCount(expected);
    ADD_FAILURE() << test.test_suite_name() << "." << test.name() << " left the default thread count at " << left
                  << " (the process default is " << expected << "): restore it with test::ThreadCountGuard";
  }
};

[[maybe_unused]] const bool registered = [] {
  ::testing::UnitTest::GetInstance()->listeners().Append(new ThreadCountIsRestored);
  return true;
}();

}  // namespace

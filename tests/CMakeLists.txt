# One test executable per layer; files mirror the sources (control/kde.cpp -> control/kde_test.cpp).
function(swarm_add_test_suite name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  # global_state_check.cpp: every test must leave the process-wide thread pool as it found it.
  add_executable(${name} ${ARG_SOURCES} ${PROJECT_SOURCE_DIR}/tests/common/global_state_check.cpp)
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} swarm_warnings GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  # build/bin/ is for the scenario executables users run; test binaries stay beside their CMakeLists.
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${name}")
endfunction()

add_subdirectory(common)
add_subdirectory(control)
add_subdirectory(engine)
add_subdirectory(render)
add_subdirectory(scenarios)
option(SWARM_FUZZ "Build the libFuzzer targets in tests/fuzz (needs clang)" OFF)
if(SWARM_FUZZ)
  add_subdirectory(fuzz)
endif()
if(SWARM_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()

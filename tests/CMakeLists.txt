# One test executable per layer; files mirror the sources (control/kde.cpp -> control/kde_test.cpp).
function(swarm_add_test_suite name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} swarm_warnings GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  # build/bin/ is for the scenario executables users run; test binaries stay beside their CMakeLists.
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${name}")
endfunction()

add_subdirectory(control)
add_subdirectory(engine)
add_subdirectory(render)
add_subdirectory(scenarios)
if(SWARM_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()

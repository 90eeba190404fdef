swarm_add_test_suite(scenario_tests
  SOURCES config_test.cpp outputs_test.cpp simulation_test.cpp run_test.cpp determinism_test.cpp registry_test.cpp
          evaluation_test.cpp inputs_test.cpp replay_test.cpp
          run_directory_test.cpp
          partition_validation_test.cpp
          ../control/alloc_counter.cpp
  LIBS swarm_scenario)
# Each part's own tests, mirroring scenarios/parts/.
file(GLOB swarm_part_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/parts/*_test.cpp)
target_sources(scenario_tests PRIVATE ${swarm_part_tests})

# The executables as a user meets them: exit codes and messages for bad input, SIGINT mid-run.
add_test(NAME transport_cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/transport_cli_test.sh $<TARGET_FILE:transport>)
set_tests_properties(transport_cli PROPERTIES LABELS "cli" TIMEOUT 300)
# SIGTERM, SIGINT (with video) and SIGKILL mid-run: what each leaves on disk.
add_test(NAME transport_interrupt COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/interrupt_test.sh $<TARGET_FILE:transport>)
set_tests_properties(transport_interrupt PROPERTIES LABELS "cli" TIMEOUT 300)
# docs/config.md is generated from the parameter table: it must match a fresh `transport --help`.
add_test(NAME config_reference COMMAND ${PROJECT_SOURCE_DIR}/scripts/config-reference --check $<TARGET_FILE:transport>)
set_tests_properties(config_reference PROPERTIES LABELS "cli")

# Batches (sweep, robustness): the shared machinery, then both executables end to end.
target_sources(scenario_tests PRIVATE batch_test.cpp)
target_link_libraries(scenario_tests PRIVATE swarm_batch)
add_test(NAME sweep_cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/sweep_cli_test.sh $<TARGET_FILE_DIR:sweep>)
set_tests_properties(sweep_cli PROPERTIES LABELS "cli" TIMEOUT 300)
add_dependencies(scenario_tests sweep robustness)
# The benchmark: its statistics in-process, its command end to end (the executable, next to transport).
target_sources(scenario_tests PRIVATE benchmark_test.cpp)
target_compile_definitions(scenario_tests PRIVATE SWARM_BENCHMARK_EXE="$<TARGET_FILE:benchmark>")
add_dependencies(scenario_tests benchmark)

# The built-in scenarios: semantics in-process, then every executable end to end.
target_sources(scenario_tests PRIVATE suite_test.cpp)
add_test(NAME suite_cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/suite_cli_test.sh $<TARGET_FILE_DIR:transport>)
set_tests_properties(suite_cli PROPERTIES LABELS "cli" TIMEOUT 300)

# Installed as a package, the library builds and runs examples/custom_parts (docs/extending.md).
add_test(NAME install_and_example COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-install ${CMAKE_BINARY_DIR})
set_tests_properties(install_and_example PROPERTIES LABELS "cli" TIMEOUT 600)

# One run per output directory (reruns SIGKILLed at random points, a numerical fault, a
# full disk), one writer per directory, and an interrupt in every phase (docs/reliability.md).
add_test(NAME reliability COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/reliability_test.sh $<TARGET_FILE_DIR:transport>)
set_tests_properties(reliability PROPERTIES LABELS "cli" TIMEOUT 400)

# One run across MPI ranks: bitwise the same strips on threads, stops and failures on one rank end
# every rank (docs/usage.md). MPI is a dependency (scripts/install-deps): no mpiexec fails the test.
if(SWARM_WITH_MPI)
  set(swarm_mpiexec ${MPIEXEC_EXECUTABLE})
  if(NOT swarm_mpiexec)
    set(swarm_mpiexec mpirun)
  endif()
  add_test(NAME transport_mpi COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/mpi_run_test.sh $<TARGET_FILE_DIR:transport> ${swarm_mpiexec})
  set_tests_properties(transport_mpi PROPERTIES LABELS "cli" TIMEOUT 300)
endif()

# The learning environment (scenarios/learning/).
add_subdirectory(learning)

swarm_add_test_suite(scenario_tests
  SOURCES config_test.cpp outputs_test.cpp simulation_test.cpp run_test.cpp
  LIBS swarm_scenario)

# The executables as a user meets them: exit codes and messages for bad input, SIGINT mid-run.
add_test(NAME transport_cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/transport_cli_test.sh $<TARGET_FILE:transport>)
set_tests_properties(transport_cli PROPERTIES LABELS "cli" TIMEOUT 300)

# Batches (sweep, robustness): the shared machinery, then both executables end to end.
target_sources(scenario_tests PRIVATE batch_test.cpp)
target_link_libraries(scenario_tests PRIVATE swarm_batch)
add_test(NAME sweep_cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/sweep_cli_test.sh $<TARGET_FILE_DIR:sweep>)
set_tests_properties(sweep_cli PROPERTIES LABELS "cli" TIMEOUT 300)
add_dependencies(scenario_tests sweep robustness)

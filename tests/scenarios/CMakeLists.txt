swarm_add_test_suite(scenario_tests
  SOURCES config_test.cpp outputs_test.cpp simulation_test.cpp run_test.cpp
  LIBS swarm_scenario)

# The executables as a user meets them: exit codes and messages for bad input, SIGINT mid-run.
add_test(NAME transport_cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/transport_cli_test.sh $<TARGET_FILE:transport>)
set_tests_properties(transport_cli PROPERTIES LABELS "cli" TIMEOUT 300)

swarm_add_test_suite(common_tests
  SOURCES rng_test.cpp parallel_test.cpp cell_list_test.cpp lanes_test.cpp
  LIBS swarm_common)

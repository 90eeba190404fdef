# The learning environment (scenarios/learning/): its own suite, so the scenario suite's build
# does not wait for it.
swarm_add_test_suite(learning_tests
  SOURCES swarm_env_test.cpp vector_env_test.cpp ../../control/alloc_counter.cpp
  LIBS swarm_learning)

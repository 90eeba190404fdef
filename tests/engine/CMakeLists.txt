swarm_add_test_suite(engine_tests
  SOURCES world_description_test.cpp placement_test.cpp world_test.cpp point_world_test.cpp partitioned_world_test.cpp partitioned_world_ranks_test.cpp partition_validation_test.cpp
          diff_drive_world_test.cpp
  LIBS swarm_engine swarm_control)

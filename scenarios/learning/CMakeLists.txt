# The learning environment (docs/learning.md): agents, observations, rewards and batches of
# simulations over the scenario library; the Python module's swarmfield.env and VectorEnv use it.
add_library(swarm_learning env_params.cpp swarm_env.cpp vector_env.cpp)
target_include_directories(swarm_learning PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(swarm_learning PUBLIC swarm_scenario PRIVATE swarm_warnings)

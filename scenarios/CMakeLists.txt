# The scenario library composes engine, control and render; nothing depends on it but the
# executables and their tests.
add_library(swarm_scenario
  config.cpp
  simulation.cpp
  outputs.cpp
  run.cpp
)
target_include_directories(swarm_scenario PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(swarm_scenario PUBLIC swarm_engine swarm_control swarm_render
  PRIVATE swarm_warnings PkgConfig::TOMLPP)

function(swarm_add_scenario name)
  add_executable(${name} apps/${name}.cpp)
  target_link_libraries(${name} PRIVATE swarm_scenario swarm_warnings)
endfunction()
swarm_add_scenario(transport)

add_executable(engine_demo apps/engine_demo.cpp)
target_link_libraries(engine_demo PRIVATE swarm_engine swarm_control swarm_warnings)

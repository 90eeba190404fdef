# The only target that links Box2D. Its public headers never name Box2D types.
add_library(swarm_engine
  world_description.cpp
  placement.cpp
  box2d_bodies.cpp
  world.cpp
  partitioned_world.cpp
  point_world.cpp
  diff_drive_world.cpp
)
target_include_directories(swarm_engine PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}> PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(swarm_engine PUBLIC swarm_common PRIVATE swarm_warnings box2d::box2d)

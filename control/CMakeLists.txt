# Pure math: links Eigen (through swarm_common) and nothing else (LEMON's headers below link nothing).
add_library(swarm_control
  grid.cpp
  kde.cpp
  target.cpp
  blur.cpp
  feedback_field.cpp
  pd_tracker.cpp
  packing.cpp
  cosine_basis.cpp
  comm_graph.cpp
  diff_drive_tracking.cpp
  sliced_wasserstein.cpp
  target_region.cpp
  bins.cpp
  markov_chain.cpp
  psg_imc.cpp
  assignment.cpp
  field_diffusion.cpp
  density_filter.cpp
)
target_include_directories(swarm_control PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}> PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(swarm_control PUBLIC swarm_common PRIVATE swarm_warnings PkgConfig::STB)
# LEMON (liblemon-dev) for the assignment's network simplex: header-only as assignment.cpp uses it
# (StaticDigraph, NetworkSimplex), so nothing is linked and users of the library do not need it.
find_path(LEMON_INCLUDE_DIR lemon/network_simplex.h REQUIRED DOC "LEMON headers (liblemon-dev)")
target_include_directories(swarm_control SYSTEM PRIVATE ${LEMON_INCLUDE_DIR})

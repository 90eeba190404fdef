# Off-screen rendering, PNG/video output and paper-style figures. Reads snapshots only: depends on
# swarm_common, OSMesa, stb, zlib and threads; never on engine/ or control/.
add_library(swarm_render
  layout.cpp
  scene.cpp
  raster.cpp
  renderer.cpp
  png_writer.cpp
  video_pipe.cpp
  frame_output.cpp
  plots.cpp
  panels.cpp
  chart.cpp
  svg.cpp
)
target_include_directories(swarm_render PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}> PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(swarm_render PUBLIC swarm_common
  PRIVATE swarm_warnings PkgConfig::OSMESA PkgConfig::STB ZLIB::ZLIB Threads::Threads)

# Multi-curve charts with bands and a legend (the batch tools' compare.png).
target_sources(swarm_render PRIVATE line_plot.cpp)

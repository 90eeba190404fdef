swarm_add_test_suite(render_tests
  SOURCES layout_test.cpp scene_test.cpp raster_test.cpp renderer_test.cpp png_writer_test.cpp
          video_pipe_test.cpp frame_output_test.cpp plots_test.cpp
  LIBS swarm_render PkgConfig::STB)
# raster.hpp is private to render/; its test reaches it directly.
target_include_directories(render_tests PRIVATE ${PROJECT_SOURCE_DIR}/render)
# Headless by construction: ctest runs the tests without DISPLAY (the discovered test names are only
# known at ctest time, so the properties are set from an include file read after the discovery one).
set(SWARM_RENDER_TEST_ENV "")
if(SWARM_SANITIZE)
  # Mesa's llvmpipe keeps allocations alive past exit (its shader cache and threads); our own code is
  # checked for leaks by the suppression list, which names only Mesa's libraries.
  set(SWARM_RENDER_TEST_ENV ";LSAN_OPTIONS=set:suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan_mesa.supp")
endif()
configure_file(environment.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/render_environment.cmake @ONLY)
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CMAKE_CURRENT_BINARY_DIR}/render_environment.cmake)

# The version every executable reports (--version) and every summary.json records: the project's
# and the git commit, refreshed at each build (cmake/version.cmake).
set(SWARM_VERSION_HEADER ${CMAKE_BINARY_DIR}/generated/swarm_version_info.hpp)
add_custom_target(swarm_version
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUTPUT=${SWARM_VERSION_HEADER}
          -DVERSION=${PROJECT_VERSION} -P ${PROJECT_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${SWARM_VERSION_HEADER}
  COMMENT "swarmfield version header")

# The scenario library composes engine, control and render; nothing depends on it but the
# executables and their tests.
add_library(swarm_scenario
  config.cpp
  registry.cpp
  model.cpp
  obstacles.cpp
  factory.cpp
  simulation.cpp
  recorder.cpp
  evaluation.cpp
  bin_counts.cpp
  replay.cpp
  outputs.cpp
  run.cpp
  run_directory.cpp
  presets.cpp
  builtin_parts.cpp
  ranks.cpp
  version.cpp
)
add_dependencies(swarm_scenario swarm_version)
set_source_files_properties(version.cpp PROPERTIES OBJECT_DEPENDS ${SWARM_VERSION_HEADER})
target_include_directories(swarm_scenario PRIVATE ${CMAKE_BINARY_DIR}/generated)
# The built-in parts, one file each (scenarios/parts/), registered in builtin_parts.cpp: a new part
# is its file plus one line there.
file(GLOB swarm_parts CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/parts/*.cpp)
target_sources(swarm_scenario PRIVATE ${swarm_parts})
target_include_directories(swarm_scenario PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(swarm_scenario PUBLIC swarm_engine swarm_control swarm_render
  PRIVATE swarm_warnings PkgConfig::TOMLPP)

# MPI: `sweep` spreads its runs over ranks, and a scenario program runs one run across ranks
# (scenarios/ranks.hpp; the transport in mpi/, linked into the programs, registers itself).
find_package(MPI COMPONENTS CXX QUIET)
option(SWARM_WITH_MPI "Build sweep and the scenario programs with MPI (runs over mpirun ranks)" ${MPI_CXX_FOUND})
if(SWARM_WITH_MPI)
  if(NOT MPI_CXX_FOUND)
    message(FATAL_ERROR "SWARM_WITH_MPI is ON but no MPI C++ library was found (apt-get install libopenmpi-dev)")
  endif()
  add_library(swarm_mpi_ranks OBJECT mpi/mpi_ranks.cpp)
  target_link_libraries(swarm_mpi_ranks PUBLIC swarm_scenario MPI::MPI_CXX PRIVATE swarm_warnings)
endif()

function(swarm_add_scenario name)
  add_executable(${name} apps/${name}.cpp)
  target_link_libraries(${name} PRIVATE swarm_scenario swarm_warnings)
  if(SWARM_WITH_MPI)
    target_link_libraries(${name} PRIVATE swarm_mpi_ranks)
  endif()
endfunction()
# The built-in scenarios (presets.cpp, docs/scenarios.md).
swarm_add_scenario(transport)
foreach(scenario obstacles crowding mixed failures relay spell large large10k)
  swarm_add_scenario(${scenario})
endforeach()

add_executable(engine_demo apps/engine_demo.cpp)
target_link_libraries(engine_demo PRIVATE swarm_scenario swarm_warnings)

# Batches of runs: child processes of a scenario executable, a local job pool, results
# read back from the runs' files. `sweep` can also spread its runs over MPI ranks.
add_library(swarm_batch batch/grid_file.cpp batch/job_pool.cpp batch/results.cpp batch/tables.cpp
  batch/tool_options.cpp batch/benchmark.cpp)
target_include_directories(swarm_batch PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(swarm_batch PUBLIC swarm_scenario PRIVATE swarm_warnings PkgConfig::TOMLPP)
add_executable(sweep apps/sweep.cpp)
target_link_libraries(sweep PRIVATE swarm_batch swarm_warnings)
add_executable(robustness apps/robustness.cpp)
target_link_libraries(robustness PRIVATE swarm_batch swarm_render swarm_warnings)
# Laws x plants x seeds, ranked on law-independent metrics (docs/benchmark.md).
add_executable(benchmark apps/benchmark.cpp)
target_link_libraries(benchmark PRIVATE swarm_batch swarm_warnings)
add_dependencies(benchmark transport)
# Central vs distributed density estimation (docs/distributed.md).
add_executable(distributed apps/distributed.cpp)
target_link_libraries(distributed PRIVATE swarm_batch swarm_render swarm_warnings)
add_dependencies(distributed transport)
# The scenario executables a batch runs are looked up next to it: build them along.
add_dependencies(sweep transport)
add_dependencies(robustness transport)
if(SWARM_WITH_MPI)
  target_link_libraries(sweep PRIVATE MPI::MPI_CXX)
  target_compile_definitions(sweep PRIVATE SWARM_WITH_MPI)
endif()

# The learning environment and its batches (docs/learning.md), for the Python module.
add_subdirectory(learning)

cmake_minimum_required(VERSION 3.25)
project(swarmfield VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SWARM_WERROR "Treat warnings as errors" OFF)
option(SWARM_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(SWARM_BUILD_TESTS "Build the GoogleTest suite" ON)
option(SWARM_BUILD_BENCHMARKS "Build the benchmarks (Google Benchmark)" ON)
option(SWARM_BUILD_VIEWER "Build the browser replay viewer and `view` (node, npm, cpp-httplib; browser tests need chromium)" ON)
# Debian's interpreter, whose python3-numpy and python3-pytest the tests use (not a pyenv shim on PATH).
if(NOT PYTHON_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(PYTHON_EXECUTABLE /usr/bin/python3)
endif()
find_package(pybind11 CONFIG QUIET)
option(SWARM_BUILD_PYTHON "Build the Python module (pybind11, python3-numpy)" ${pybind11_FOUND})
if(SWARM_BUILD_PYTHON)
  # The static libraries go into the Python extension, a shared object.
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
include(GNUInstallDirs)

# Warnings for our own targets only (not for system headers).
add_library(swarm_warnings INTERFACE)
target_compile_options(swarm_warnings INTERFACE -Wall -Wextra -Wpedantic
  $<$<BOOL:${SWARM_WERROR}>:-Werror>
  # GCC 12 reports false -Wrestrict positives inside std::string concatenation (GCC PR 105329).
  $<$<CXX_COMPILER_ID:GNU>:-Wno-restrict>
  # Nothing reads errno after <cmath> calls; without it std::sqrt inlines to one instruction and
  # vectorises (results are the same: sqrt is correctly rounded either way).
  -fno-math-errno)
if(SWARM_SANITIZE)
  target_compile_options(swarm_warnings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
    -fno-sanitize-recover=undefined)
  target_link_options(swarm_warnings INTERFACE -fsanitize=address,undefined)
  # GCC's flow analysis sees through the sanitizer instrumentation badly and reports false
  # -Wmaybe-uninitialized on std::variant moves; the Release build keeps the warning as an error.
  target_compile_options(swarm_warnings INTERFACE $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(box2d 2.4 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)

add_subdirectory(common)
add_subdirectory(control)
add_subdirectory(engine)
add_subdirectory(render)
add_subdirectory(scenarios)
if(SWARM_BUILD_VIEWER)
  add_subdirectory(viewer)
endif()

# Installing: headers, libraries, executables and swarmfieldConfig.cmake, so that another project
# says find_package(swarmfield) and links swarmfield::scenario (examples/custom_parts).
include(CMakePackageConfigHelpers)
set(SWARM_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/swarmfield)
foreach(layer common control engine render scenario batch)
  set_target_properties(swarm_${layer} PROPERTIES EXPORT_NAME ${layer})
endforeach()
set_target_properties(swarm_warnings PROPERTIES EXPORT_NAME warnings)
install(TARGETS swarm_common swarm_control swarm_engine swarm_render swarm_scenario swarm_batch swarm_warnings
  EXPORT swarmfieldTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY common/include/ control/include/ engine/include/ render/include/ scenarios/include/
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS transport obstacles crowding mixed failures relay spell large large10k sweep robustness distributed benchmark
  engine_demo
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(EXPORT swarmfieldTargets NAMESPACE swarmfield:: DESTINATION ${SWARM_CMAKE_DIR})
configure_package_config_file(cmake/swarmfieldConfig.cmake.in ${CMAKE_BINARY_DIR}/swarmfieldConfig.cmake
  INSTALL_DESTINATION ${SWARM_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_BINARY_DIR}/swarmfieldConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/swarmfieldConfig.cmake ${CMAKE_BINARY_DIR}/swarmfieldConfigVersion.cmake
  DESTINATION ${SWARM_CMAKE_DIR})

if(SWARM_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()
if(SWARM_BUILD_PYTHON)
  if(NOT pybind11_FOUND)
    message(FATAL_ERROR "SWARM_BUILD_PYTHON is ON but pybind11 was not found (apt-get install pybind11-dev)")
  endif()
  add_subdirectory(python)  # after enable_testing: it adds the pytest suite to ctest
endif()


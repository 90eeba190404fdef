# libFuzzer targets (docs/reliability.md); scripts/fuzz builds them in build-fuzz and runs them.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "SWARM_FUZZ needs libFuzzer, i.e. clang: -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14")
endif()
set(sanitizers -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
# The code the inputs reach gets coverage feedback and the same sanitizers; consumers link the runtimes.
foreach(lib swarm_control swarm_scenario)
  target_compile_options(${lib} PRIVATE -fsanitize=fuzzer-no-link ${sanitizers})
  target_link_options(${lib} INTERFACE ${sanitizers})
endforeach()

function(swarm_add_fuzzer name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN} swarm_warnings)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer ${sanitizers})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer ${sanitizers})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
endfunction()
swarm_add_fuzzer(config_fuzz swarm_scenario)
swarm_add_fuzzer(target_spec_fuzz swarm_control)
swarm_add_fuzzer(png_target_fuzz swarm_control PkgConfig::STB)
# stb_image, compiled into this fuzzer, calls memcpy(NULL, src, 0) for a zero-length IDAT chunk: undefined
# by the letter, harmless with glibc, and upstream's code (docs/reliability.md), so that one check is off here.
set_source_files_properties(png_target_fuzz.cpp PROPERTIES COMPILE_OPTIONS -fno-sanitize=nonnull-attribute)

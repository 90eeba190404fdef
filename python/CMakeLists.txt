# The Python module (docs/python.md): build/python/swarmfield is an importable package
# (PYTHONPATH=build/python), and `cmake --install` puts it into the interpreter's dist-packages.
# env.cpp: the learning environment (swarmfield.env, VectorEnv; docs/learning.md) over swarm_learning;
# plots.cpp: line charts with the executables' renderer.
pybind11_add_module(_swarmfield module.cpp env.cpp plots.cpp)
target_link_libraries(_swarmfield PRIVATE swarm_scenario swarm_render swarm_learning)
set_target_properties(_swarmfield PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/swarmfield)
foreach(file __init__.py env.py)
  configure_file(swarmfield/${file} ${CMAKE_BINARY_DIR}/python/swarmfield/${file} COPYONLY)
endforeach()

# Where the interpreter looks under the install prefix (Debian: lib/python3.11/dist-packages below /usr/local).
execute_process(COMMAND ${PYTHON_EXECUTABLE} -c
  "import sysconfig; print(sysconfig.get_path('platlib', vars={'platbase': '', 'base': ''}).lstrip('/'))"
  OUTPUT_VARIABLE SWARM_PYTHON_SITE OUTPUT_STRIP_TRAILING_WHITESPACE)
if(SWARM_PYTHON_SITE MATCHES "^local/")  # Debian's posix_local scheme: relative to /usr, i.e. /usr/local/...
  string(REGEX REPLACE "^local/" "" SWARM_PYTHON_SITE "${SWARM_PYTHON_SITE}")
endif()
set(SWARM_PYTHON_INSTALL_DIR ${SWARM_PYTHON_SITE} CACHE STRING "Where the swarmfield package goes below the install prefix")
install(TARGETS _swarmfield LIBRARY DESTINATION ${SWARM_PYTHON_INSTALL_DIR}/swarmfield)
install(FILES swarmfield/__init__.py swarmfield/env.py DESTINATION ${SWARM_PYTHON_INSTALL_DIR}/swarmfield)

if(SWARM_BUILD_TESTS)
  # The pytest suite and the examples, through ctest (scripts/test runs them; CI too).
  set(swarm_python_env "PYTHONPATH=${CMAKE_BINARY_DIR}/python;SWARM_BIN_DIR=${CMAKE_BINARY_DIR}/bin")
  add_test(NAME python_tests COMMAND ${PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python_tests PROPERTIES LABELS "python" TIMEOUT 600 ENVIRONMENT "${swarm_python_env}")
  foreach(example paper compare_laws analysis learn)
    add_test(NAME python_example_${example}
             COMMAND ${PYTHON_EXECUTABLE} ${PROJECT_SOURCE_DIR}/examples/python/${example}.py --quick
             WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
    set_tests_properties(python_example_${example} PROPERTIES LABELS "python" TIMEOUT 300 ENVIRONMENT "${swarm_python_env}")
  endforeach()
endif()

# The Python package `rangepose` (pybind11 + numpy): build/python/rangepose/
# holds the compiled core _rangepose and the pure-Python files, so that
#   PYTHONPATH=build/python python3 -c "import rangepose"
# works after the build; `cmake --install` puts the package into
# RANGEPOSE_PYTHON_INSTALL_DIR under the prefix (README, "Python").
pybind11_add_module(rangepose_python MODULE NO_EXTRAS src/rangepose_module.cc)
set_target_properties(rangepose_python PROPERTIES
  OUTPUT_NAME _rangepose
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python/rangepose)
target_link_libraries(rangepose_python PRIVATE rangepose_cli_estimate)
target_compile_definitions(rangepose_python PRIVATE
  RANGEPOSE_VERSION="${PROJECT_VERSION}")

set(_rangepose_python_files __init__.py __init__.pyi _rangepose.pyi py.typed)
foreach(f ${_rangepose_python_files})
  configure_file(rangepose/${f} ${PROJECT_BINARY_DIR}/python/rangepose/${f}
                 COPYONLY)
endforeach()

# Debian's python3 looks in /usr/lib/python3/dist-packages for the /usr
# prefix and in <prefix>/lib/python3.X/dist-packages for /usr/local.
if(CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  set(_rangepose_python_dir lib/python3/dist-packages)
else()
  set(_rangepose_python_dir
      lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages)
endif()
set(RANGEPOSE_PYTHON_INSTALL_DIR ${_rangepose_python_dir} CACHE STRING
    "Where (relative to the prefix) cmake --install puts the Python package")
install(TARGETS rangepose_python
        LIBRARY DESTINATION ${RANGEPOSE_PYTHON_INSTALL_DIR}/rangepose)
foreach(f ${_rangepose_python_files})
  install(FILES rangepose/${f}
          DESTINATION ${RANGEPOSE_PYTHON_INSTALL_DIR}/rangepose)
endforeach()

if(RANGEPOSE_BUILD_TESTS)
  execute_process(COMMAND ${Python3_EXECUTABLE} -c "import pytest, numpy"
                  RESULT_VARIABLE _rangepose_has_pytest OUTPUT_QUIET
                  ERROR_QUIET)
  if(_rangepose_has_pytest EQUAL 0)
    set(_rangepose_pytest ${Python3_EXECUTABLE} -m pytest -q -s
        -p no:cacheprovider)
    add_test(NAME python_tests
             COMMAND ${_rangepose_pytest} ${CMAKE_CURRENT_SOURCE_DIR}/tests
                     --ignore=${CMAKE_CURRENT_SOURCE_DIR}/tests/test_threads.py)
    add_test(NAME python_threads
             COMMAND ${_rangepose_pytest}
                     ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_threads.py)
    set_tests_properties(python_tests python_threads PROPERTIES
      ENVIRONMENT
        "PYTHONPATH=${PROJECT_BINARY_DIR}/python;RANGEPOSE_CLI=$<TARGET_FILE:rangepose_cli>;RANGEPOSE_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
      TIMEOUT 600)
    # The example runs (briefly) through the same package.
    execute_process(COMMAND ${Python3_EXECUTABLE} -c "import matplotlib"
                    RESULT_VARIABLE _rangepose_has_matplotlib OUTPUT_QUIET
                    ERROR_QUIET)
    if(_rangepose_has_matplotlib EQUAL 0)
      add_test(NAME python_example_monte_carlo
               COMMAND ${Python3_EXECUTABLE}
                       ${PROJECT_SOURCE_DIR}/examples/python/monte_carlo.py
                       --trials=20 --sizes=5,15
                       --output=${CMAKE_CURRENT_BINARY_DIR}/monte_carlo.png)
      set_tests_properties(python_example_monte_carlo PROPERTIES
        ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python"
        PASS_REGULAR_EXPRESSION "wrote .*monte_carlo.png")
    endif()
    # The threads test compares wall times: nothing else may run then.
    set_tests_properties(python_threads PROPERTIES RUN_SERIAL TRUE)
  else()
    message(WARNING "rangepose: ${Python3_EXECUTABLE} lacks pytest or numpy "
            "(Debian: python3-pytest python3-numpy); the Python tests are "
            "not added")
  endif()
endif()

include(GoogleTest)

# Every *_test.cc under tests/<module> becomes one GoogleTest executable.
function(rangepose_add_gtest source)
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${ARGN} rangepose::testing GTest::gtest
                        GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "RANGEPOSE_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endfunction()

file(GLOB _core_tests CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/core/*_test.cc)
foreach(t ${_core_tests})
  rangepose_add_gtest(${t} rangepose::core)
endforeach()
# Validation is checked through the solvers that call it, too.
target_link_libraries(validation_test PRIVATE rangepose::globalinit)

file(GLOB _globalinit_tests CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/globalinit/*_test.cc)
foreach(t ${_globalinit_tests})
  rangepose_add_gtest(${t} rangepose::globalinit)
endforeach()

# The template generator's test needs no Ceres either.
add_subdirectory(tools)
# With RANGEPOSE_GLOBALINIT_ONLY (no Ceres): core and globalinit only.
if(RANGEPOSE_GLOBALINIT_ONLY)
  return()
endif()

file(GLOB _cost_function_tests CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/cost_functions/*_test.cc)
foreach(t ${_cost_function_tests})
  rangepose_add_gtest(${t} rangepose::cost_functions)
endforeach()

file(GLOB _solver_tests CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/solvers/*_test.cc)
foreach(t ${_solver_tests})
  rangepose_add_gtest(${t} rangepose::solvers)
endforeach()
# The chain refinement is internal to the solvers library.
target_include_directories(chain_refinement_test
                           PRIVATE ${PROJECT_SOURCE_DIR}/solvers/src)

add_subdirectory(cli)
add_subdirectory(readme)
add_subdirectory(examples)
# The pipeline's stages are internal to the solvers library.
target_include_directories(pipeline_stages_test
                           PRIVATE ${PROJECT_SOURCE_DIR}/solvers/src)
# The online estimator's warm path is internal to the solvers library.
target_include_directories(online_warm_test
                           PRIVATE ${PROJECT_SOURCE_DIR}/solvers/src)

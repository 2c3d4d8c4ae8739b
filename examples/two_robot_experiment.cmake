# examples/two_robot_experiment: the seed paper's two-robot experiment
# (Sec. VI, Fig. 5), in simulation. Included from examples/CMakeLists.txt;
# paths are taken from this file's directory so that it works from any
# including directory. The runs come from the two-robot simulator
# (rangepose::testing, testing/). The PNGs are drawn by gnuplot with
# plot_two_robot_experiment.gp (found through the compiled-in default of
# --plot_script).
if(TARGET rangepose_testing)
  add_executable(two_robot_experiment
    ${CMAKE_CURRENT_LIST_DIR}/two_robot_experiment.cc)
  target_compile_definitions(two_robot_experiment PRIVATE
    RANGEPOSE_TWO_ROBOT_EXPERIMENT_PLOT_SCRIPT="${CMAKE_CURRENT_LIST_DIR}/plot_two_robot_experiment.gp")
  find_package(Threads REQUIRED)
  target_link_libraries(two_robot_experiment PRIVATE
    rangepose::testing rangepose::solvers rangepose_example_flags gflags
    Threads::Threads)
endif()

# examples/monte_carlo: the seed paper's Monte Carlo simulation (Sec. V,
# Fig. 3 and Fig. 4). Included from examples/CMakeLists.txt; paths are taken
# from this file's directory so that it works from any including directory.
# The instances come from the random-walk generator shared with the tests
# (rangepose/testing/instances.h, rangepose::testing). The PNGs are drawn by
# gnuplot with plot_monte_carlo.gp (found through the compiled-in default of
# --plot_script).
if(TARGET rangepose_testing)
  add_executable(monte_carlo ${CMAKE_CURRENT_LIST_DIR}/monte_carlo.cc)
  target_compile_definitions(monte_carlo PRIVATE
    RANGEPOSE_MONTE_CARLO_PLOT_SCRIPT="${CMAKE_CURRENT_LIST_DIR}/plot_monte_carlo.gp")
  find_package(Threads REQUIRED)
  target_link_libraries(monte_carlo PRIVATE
    rangepose::testing rangepose::solvers rangepose_example_flags gflags
    Threads::Threads)
endif()

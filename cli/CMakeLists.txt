# The rangepose command-line program and its JSON reader/writer.
# rangepose_json_io is also the fuzzing target: it never throws or aborts.
# It depends on globalinit/ only (no Ceres).
add_library(rangepose_json_io STATIC json_io.cc)
target_include_directories(rangepose_json_io PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>)
target_link_libraries(rangepose_json_io PUBLIC
  rangepose::globalinit nlohmann_json::nlohmann_json)

# From the parsed input to rangepose::Estimate() (solvers/) and back, and
# the whole program on a document (solve.h; also used by python/).
add_library(rangepose_cli_estimate STATIC estimate_io.cc solve.cc)
target_link_libraries(rangepose_cli_estimate PUBLIC
  rangepose_json_io rangepose::solvers)

# The executable is bin/rangepose; the target is rangepose_cli because
# "rangepose" is the interface library of the whole project.
add_executable(rangepose_cli rangepose_main.cc)
set_target_properties(rangepose_cli PROPERTIES OUTPUT_NAME rangepose)
target_link_libraries(rangepose_cli PRIVATE rangepose_cli_estimate gflags)
target_compile_definitions(rangepose_cli PRIVATE
  RANGEPOSE_VERSION="${PROJECT_VERSION}")

install(TARGETS rangepose_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# pyfg factor-graph files (pyfg_io) and the CLI's team and stream modes
# (team_cli, stream_io).
find_package(ZLIB REQUIRED)
add_library(rangepose_pyfg_io STATIC pyfg_io.cc)
target_include_directories(rangepose_pyfg_io PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>)
target_link_libraries(rangepose_pyfg_io PUBLIC rangepose::solvers
  PRIVATE ZLIB::ZLIB)
add_library(rangepose_cli_team STATIC team_cli.cc team_json_io.cc stream_io.cc
  online_cli.cc)
target_link_libraries(rangepose_cli_team PUBLIC rangepose_pyfg_io
  rangepose_json_io nlohmann_json::nlohmann_json)
target_link_libraries(rangepose_cli PRIVATE rangepose_cli_team)

# Tests of the JSON reader/writer (json_io_test), of the bridge to
# rangepose::Estimate (estimate_io_test), of the built rangepose
# executable (rangepose_cli_test, which runs it with std::system), and of bad,
# extreme and adversarial input through all three (bad_input_test).
set(_examples_dir ${PROJECT_SOURCE_DIR}/examples/data)

rangepose_add_gtest(${CMAKE_CURRENT_SOURCE_DIR}/json_io_test.cc
  rangepose_json_io nlohmann_json::nlohmann_json)
target_compile_definitions(json_io_test PRIVATE
  RANGEPOSE_EXAMPLES_DIR="${_examples_dir}")

rangepose_add_gtest(${CMAKE_CURRENT_SOURCE_DIR}/estimate_io_test.cc
  rangepose_cli_estimate nlohmann_json::nlohmann_json)
target_compile_definitions(estimate_io_test PRIVATE
  RANGEPOSE_EXAMPLES_DIR="${_examples_dir}")

rangepose_add_gtest(${CMAKE_CURRENT_SOURCE_DIR}/rangepose_cli_test.cc
  rangepose_json_io nlohmann_json::nlohmann_json)
target_compile_definitions(rangepose_cli_test PRIVATE
  RANGEPOSE_CLI_PATH="$<TARGET_FILE:rangepose_cli>"
  RANGEPOSE_EXAMPLES_DIR="${_examples_dir}")
add_dependencies(rangepose_cli_test rangepose_cli)

rangepose_add_gtest(${CMAKE_CURRENT_SOURCE_DIR}/bad_input_test.cc
  rangepose_cli_estimate nlohmann_json::nlohmann_json)
target_compile_definitions(bad_input_test PRIVATE
  RANGEPOSE_CLI_PATH="$<TARGET_FILE:rangepose_cli>")
add_dependencies(bad_input_test rangepose_cli)

# The pyfg reader and writer (pyfg_io_test).
find_package(ZLIB REQUIRED)
rangepose_add_gtest(${CMAKE_CURRENT_SOURCE_DIR}/pyfg_io_test.cc
  rangepose_pyfg_io ZLIB::ZLIB)

# The team JSON reader and writer (team_json_io_test).
rangepose_add_gtest(${CMAKE_CURRENT_SOURCE_DIR}/team_json_io_test.cc
  rangepose_cli_team rangepose::testing)

# The rangepose executable in team mode (team_cli_test).
rangepose_add_gtest(${CMAKE_CURRENT_SOURCE_DIR}/team_cli_test.cc
  rangepose_cli_team nlohmann_json::nlohmann_json)
target_compile_definitions(team_cli_test PRIVATE
  RANGEPOSE_CLI_PATH="$<TARGET_FILE:rangepose_cli>")
add_dependencies(team_cli_test rangepose_cli)

# The stream mode's reader and writer and the executable on stream
# documents (stream_cli_test).
rangepose_add_gtest(${CMAKE_CURRENT_SOURCE_DIR}/stream_cli_test.cc
  rangepose_cli_team nlohmann_json::nlohmann_json)
target_compile_definitions(stream_cli_test PRIVATE
  RANGEPOSE_CLI_PATH="$<TARGET_FILE:rangepose_cli>"
  RANGEPOSE_EXAMPLES_DIR="${_examples_dir}")
add_dependencies(stream_cli_test rangepose_cli)

# The rangepose executable in online mode (online_cli_test).
rangepose_add_gtest(${CMAKE_CURRENT_SOURCE_DIR}/online_cli_test.cc
  nlohmann_json::nlohmann_json)
target_compile_definitions(online_cli_test PRIVATE
  RANGEPOSE_CLI_PATH="$<TARGET_FILE:rangepose_cli>"
  RANGEPOSE_EXAMPLES_DIR="${PROJECT_SOURCE_DIR}/examples/data")
add_dependencies(online_cli_test rangepose_cli)

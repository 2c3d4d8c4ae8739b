# An out-of-tree project that uses an installed rangepose, as a user would:
#   cmake -S tests/consumer -B /tmp/consumer -DCMAKE_PREFIX_PATH=<prefix>
# Built and run by scripts/run_tests.sh (rangepose_consumer, then
# embed_in_slam_backend --check); not part of the main build.
cmake_minimum_required(VERSION 3.16)
project(rangepose_consumer LANGUAGES CXX)

find_package(rangepose CONFIG REQUIRED)
message(STATUS "rangepose ${rangepose_VERSION} from ${rangepose_DIR}")

add_executable(rangepose_consumer main.cc)
target_link_libraries(rangepose_consumer PRIVATE rangepose::rangepose)
# The README's snippets (tests/readme) and the SLAM-backend example, built
# against the installed package as a user would.
add_executable(embed_in_slam_backend
  ${CMAKE_CURRENT_LIST_DIR}/../../examples/embed_in_slam_backend.cc)
target_link_libraries(embed_in_slam_backend PRIVATE rangepose::rangepose)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(rangepose_consumer PRIVATE -Wall -Wextra)
  target_compile_options(embed_in_slam_backend PRIVATE -Wall -Wextra)
endif()

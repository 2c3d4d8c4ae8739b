# An out-of-tree project that uses an installed rangepose, as a user would:
#   cmake -S tests/consumer -B /tmp/consumer -DCMAKE_PREFIX_PATH=<prefix>
# Built and run by scripts/run_tests.sh; not part of the main build.
cmake_minimum_required(VERSION 3.16)
project(rangepose_consumer LANGUAGES CXX)

find_package(rangepose CONFIG REQUIRED)
message(STATUS "rangepose ${rangepose_VERSION} from ${rangepose_DIR}")

add_executable(rangepose_consumer main.cc)
target_link_libraries(rangepose_consumer PRIVATE rangepose::rangepose)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(rangepose_consumer PRIVATE -Wall -Wextra)
endif()

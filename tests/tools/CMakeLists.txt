# The committed elimination template must be what the generator produces.
add_executable(template_generator_test template_generator_test.cc)
target_link_libraries(template_generator_test PRIVATE GTest::gtest
                      GTest::gtest_main)
target_compile_definitions(template_generator_test PRIVATE
  RANGEPOSE_GENERATOR_PATH="$<TARGET_FILE:rangepose_generate_template>"
  RANGEPOSE_TEMPLATE_PATH="${PROJECT_SOURCE_DIR}/globalinit/src/sdwls_template.inc")
# In a cross build the generator runs under the same emulator as the tests
# (cmake/toolchains/: qemu-aarch64 -L ...).
if(CMAKE_CROSSCOMPILING AND CMAKE_CROSSCOMPILING_EMULATOR)
  list(JOIN CMAKE_CROSSCOMPILING_EMULATOR " " _rangepose_runner)
  target_compile_definitions(template_generator_test PRIVATE
    RANGEPOSE_GENERATOR_RUNNER="${_rangepose_runner} ")
endif()
add_dependencies(template_generator_test rangepose_generate_template)
gtest_discover_tests(template_generator_test DISCOVERY_TIMEOUT 60
                     PROPERTIES TIMEOUT 600)

# Generator of the SD-WLS elimination template (globalinit/src/sdwls_template.inc).
add_executable(rangepose_generate_template generate_sdwls_template.cc)
target_compile_features(rangepose_generate_template PRIVATE cxx_std_17)

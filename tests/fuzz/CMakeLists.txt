# SPDX-License-Identifier: Apache-2.0
# The libFuzzer targets (README.md here). The fuzz preset builds the libraries with
# -fsanitize=fuzzer-no-link,address,undefined (coverage without libFuzzer's main); each target
# here links libFuzzer's main with -fsanitize=fuzzer.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "LISN_BUILD_FUZZERS needs clang and libFuzzer (Debian: clang-14, libfuzzer-14-dev): "
                      "cmake --preset fuzz")
endif()

foreach(target scene task reply scanners tools recording merge trajectory)
  add_executable(fuzz_${target} fuzz_${target}.cpp)
  target_link_libraries(fuzz_${target} PRIVATE lisn::sim nlohmann_json::nlohmann_json)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
endforeach()

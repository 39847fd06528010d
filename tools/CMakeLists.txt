# SPDX-License-Identifier: Apache-2.0
add_executable(lisn_bench_core bench_core.cpp)
target_link_libraries(lisn_bench_core PRIVATE lisn::nav lisn_warnings)
add_executable(lisn_render lisn_render.cpp)
target_link_libraries(lisn_render PRIVATE lisn::sim lisn_warnings)
add_executable(lisn_bench lisn_bench.cpp)
target_link_libraries(lisn_bench PRIVATE lisn::sim lisn_warnings)
add_executable(lisn_perf lisn_perf.cpp)
target_link_libraries(lisn_perf PRIVATE lisn::sim lisn::modulation nlohmann_json::nlohmann_json lisn_warnings)
if(LISN_BUILD_PYTHON)  # lisn_perf also times the Python package (python3 -m lisn.perf)
  target_compile_definitions(lisn_perf PRIVATE LISN_PERF_PYTHON="${Python3_EXECUTABLE}"
                             LISN_PERF_PYTHON_SITE="${LISN_PYTHON_INSTALL_DIR}" LISN_PERF_PYTHON_BUILD_DIR="${LISN_PYTHON_BUILD_DIR}")
endif()
if(LISN_INSTALL)
  # An installed lisn_bench finds its tasks under its own prefix (lisn::tasksDir), wherever
  # that prefix was installed to.
  install(TARGETS lisn_bench lisn_render lisn_perf RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

# SPDX-License-Identifier: Apache-2.0
find_package(Catch2 2.13 REQUIRED)
include(Catch)

# Catch2's main, compiled once (it is slow to compile).
add_library(lisn_test_main OBJECT main.cpp)
target_link_libraries(lisn_test_main PUBLIC Catch2::Catch2)

add_executable(lisn_tests
  test_geometry.cpp
  test_sfm.cpp
  test_controller.cpp
  test_costmap.cpp
  test_planner.cpp
  test_metrics.cpp
  test_sim.cpp
  test_tasks.cpp
  test_camera.cpp
  test_modulation.cpp
  test_names.cpp
  test_vlm.cpp
  test_servers.cpp
  test_navigator.cpp)
target_link_libraries(lisn_tests PRIVATE lisn_test_main lisn::core lisn::modulation lisn::sim nlohmann_json::nlohmann_json
                      PkgConfig::HTTPLIB Threads::Threads lisn_warnings)
catch_discover_tests(lisn_tests)

# The tests with threads (the VLM client's worker and watchdog, realtime episodes,
# cancellation) alone, for the tsan preset (.ci/run): ThreadSanitizer needs nothing else, and
# building every test file under it doubles the job's time. Not built by default.
add_executable(lisn_thread_tests EXCLUDE_FROM_ALL test_modulation.cpp test_vlm.cpp test_servers.cpp)
target_link_libraries(lisn_thread_tests PRIVATE lisn_test_main lisn::core lisn::modulation lisn::sim nlohmann_json::nlohmann_json
                      PkgConfig::HTTPLIB Threads::Threads lisn_warnings)

# Its own executable: it replaces the global operator new to count allocations. Not in a
# sanitizer build: ASan's own operator new serves the shared libraries there, so even listing
# the tests reports an alloc-dealloc mismatch.
string(TOUPPER "${CMAKE_BUILD_TYPE}" lisn_build_type)
if(NOT "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${lisn_build_type}}" MATCHES "-fsanitize=")
  add_executable(lisn_alloc_tests test_allocation.cpp)
  target_link_libraries(lisn_alloc_tests PRIVATE lisn_test_main lisn::nav lisn_warnings)
  # GCC 12 cannot see that the replaced operator new pairs with the replaced delete.
  target_compile_options(lisn_alloc_tests PRIVATE -Wno-mismatched-new-delete)
  catch_discover_tests(lisn_alloc_tests)
endif()

# The consumer: an outside project builds against LISN via find_package (from an installed
# prefix) and via add_subdirectory (from the source tree).
set(consumer_prefix ${CMAKE_BINARY_DIR}/consumer-prefix)
add_test(NAME consumer_install
  COMMAND ${CMAKE_COMMAND} --install ${CMAKE_BINARY_DIR} --prefix ${consumer_prefix})
set_tests_properties(consumer_install PROPERTIES FIXTURES_SETUP lisn_installed)
foreach(mode find_package add_subdirectory)
  add_test(NAME consumer_${mode}
    COMMAND ${CMAKE_CTEST_COMMAND} --build-and-test
      ${CMAKE_CURRENT_SOURCE_DIR}/consumer ${CMAKE_BINARY_DIR}/consumer-${mode}
      --build-generator ${CMAKE_GENERATOR}
      --build-options -DLISN_CONSUMER_MODE=${mode} -DLISN_SOURCE_DIR=${PROJECT_SOURCE_DIR}
        -DCMAKE_PREFIX_PATH=${consumer_prefix} -DCMAKE_BUILD_TYPE=Release
      --test-command lisn_consumer)
endforeach()
set_tests_properties(consumer_find_package PROPERTIES FIXTURES_REQUIRED lisn_installed)
add_test(NAME consumer_installed_programs COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/installed_test.sh ${consumer_prefix}
                                                 "$<$<BOOL:${LISN_BUILD_PYTHON}>:${Python3_EXECUTABLE}>" "${LISN_PYTHON_INSTALL_DIR}")
set_tests_properties(consumer_installed_programs PROPERTIES FIXTURES_REQUIRED lisn_installed)

# lisn_bench end to end.
add_test(NAME lisn_bench_cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:lisn_bench>)
set_tests_properties(lisn_bench_cli PROPERTIES TIMEOUT 600)
# Results that no optimisation may change (tests/golden_test.sh says how to regenerate them).
add_test(NAME golden_results COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/golden_test.sh $<TARGET_FILE:lisn_bench>
                                     ${CMAKE_CURRENT_SOURCE_DIR}/golden)
set_tests_properties(golden_results PROPERTIES TIMEOUT 900)
# The report in a real browser (headless chromium from file://); exit 77 (skipped) without one.
add_test(NAME report_in_browser COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/report_test.sh $<TARGET_FILE:lisn_bench>)
set_tests_properties(report_in_browser PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
# lisn_render --video through ffmpeg; exit 77 (skipped) without it.
add_test(NAME render_video COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/video_test.sh $<TARGET_FILE:lisn_bench> $<TARGET_FILE:lisn_render>)
set_tests_properties(render_video PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
# lisn_bench under a real one-node Slurm (job array, SIGTERM, requeue with --resume, merge);
# exit 77 (skipped) where munged, slurmctld or slurmd cannot run, e.g. not as root.
add_test(NAME slurm_job_array COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm_test.sh $<TARGET_FILE:lisn_bench>)
set_tests_properties(slurm_job_array PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77)

# The Python package (tests/python, pytest): one ctest entry per file, so they run in parallel.
if(LISN_BUILD_PYTHON)
  execute_process(COMMAND ${Python3_EXECUTABLE} -c "import pytest, numpy" RESULT_VARIABLE lisn_pytest_missing
                  OUTPUT_QUIET ERROR_QUIET)
  if(lisn_pytest_missing)
    message(FATAL_ERROR "${Python3_EXECUTABLE} cannot import pytest and numpy, which the Python tests need: run "
                        "tools/install-deps.sh (python3-pytest, python3-numpy), or configure with -DLISN_BUILD_PYTHON=OFF")
  endif()
  foreach(t env modulator examples gym)
    add_test(NAME python_${t} COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider
                                      ${CMAKE_CURRENT_SOURCE_DIR}/python/test_${t}.py)
    set_tests_properties(python_${t} PROPERTIES TIMEOUT 900
      ENVIRONMENT "PYTHONPATH=${LISN_PYTHON_BUILD_DIR};LISN_BENCH=$<TARGET_FILE:lisn_bench>;PYTHONDONTWRITEBYTECODE=1")
  endforeach()
endif()

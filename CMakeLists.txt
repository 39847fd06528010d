# SPDX-License-Identifier: Apache-2.0
cmake_minimum_required(VERSION 3.25)
project(lisn VERSION 0.1.0 DESCRIPTION "Language-instructed social navigation: library and benchmark"
        LANGUAGES CXX)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

option(LISN_BUILD_TESTS "Build the tests (ctest)" ${PROJECT_IS_TOP_LEVEL})
option(LISN_BUILD_EXAMPLES "Build the example programs" ${PROJECT_IS_TOP_LEVEL})
option(LISN_WARNINGS_AS_ERRORS "Treat warnings in LISN's own code as errors" ${PROJECT_IS_TOP_LEVEL})
option(LISN_INSTALL "Generate the install rules" ${PROJECT_IS_TOP_LEVEL})

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES AND PROJECT_IS_TOP_LEVEL)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(box2d 2.4 REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)  # Debian's libstb: stb_image_write, stb_truetype

# Warning flags for LISN's own compiled code only (never exported to consumers).
add_library(lisn_warnings INTERFACE)
target_compile_options(lisn_warnings INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion
    -Wnon-virtual-dtor -Wold-style-cast -Woverloaded-virtual -Wnull-dereference
    -Wno-missing-field-initializers>  # designated initializers leave fields at their defaults on purpose
  $<$<AND:$<BOOL:${LISN_WARNINGS_AS_ERRORS}>,$<CXX_COMPILER_ID:GNU,Clang>>:-Werror>)

# lisn::core — geometry, social force model, SFM controller (header-only; Eigen only).
add_library(lisn_core INTERFACE)
add_library(lisn::core ALIAS lisn_core)
set_target_properties(lisn_core PROPERTIES EXPORT_NAME core)
target_include_directories(lisn_core INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(lisn_core INTERFACE cxx_std_20)
# No FMA contraction: it changes rounding between compilers and flags, and determinism is a
# contract (docs/determinism.md). Consumers inherit it for the inlined core code.
target_compile_options(lisn_core INTERFACE $<$<CXX_COMPILER_ID:GNU,Clang>:-ffp-contract=off>)
target_link_libraries(lisn_core INTERFACE Eigen3::Eigen)

# lisn::modulation — the slow loop: the Modulator interface, the tools and their dispatcher,
# the rule-based and VLM modulators, record and replay. httplib and nlohmann-json stay private.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
add_library(lisn_modulation STATIC src/modulation/data_dir.cpp src/modulation/names.cpp src/modulation/tools.cpp src/modulation/rules.cpp
            src/modulation/baselines.cpp src/modulation/vlm.cpp src/modulation/vlm_protocol.cpp src/modulation/navigator_report.cpp)
add_library(lisn::modulation ALIAS lisn_modulation)
set_target_properties(lisn_modulation PROPERTIES EXPORT_NAME modulation POSITION_INDEPENDENT_CODE ON)
target_link_libraries(lisn_modulation PUBLIC lisn_core PRIVATE nlohmann_json::nlohmann_json PkgConfig::HTTPLIB
                      $<BUILD_INTERFACE:lisn_warnings>)
target_link_libraries(lisn_modulation PUBLIC Threads::Threads)
target_compile_definitions(lisn_modulation PRIVATE LISN_SOURCE_TASKS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/tasks"
                           LISN_INSTALL_TASKS_DIR="${CMAKE_INSTALL_FULL_DATADIR}/lisn/tasks")
target_include_directories(lisn_modulation PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)

# lisn::nav — the fast–slow system a robot runs: the Navigator (costmap, planner, controller,
# goal, follow target, the modulations waiting to apply), the three fast loops and the method
# registry. No simulator, no Box2D: a robot links this and feeds it real scans.
add_library(lisn_nav STATIC src/nav/navigator.cpp src/nav/social_force_loop.cpp src/nav/waypoint_tracker.cpp
            src/nav/candidate_scorer.cpp src/nav/methods.cpp src/nav/explorer.cpp)
add_library(lisn::nav ALIAS lisn_nav)
set_target_properties(lisn_nav PROPERTIES EXPORT_NAME nav POSITION_INDEPENDENT_CODE ON)
target_link_libraries(lisn_nav PUBLIC lisn_modulation PRIVATE $<BUILD_INTERFACE:lisn_warnings>)

add_subdirectory(sim)

# The `lisn` Python package (src/python, docs/python.md): pybind11 over lisn::sim.
option(LISN_BUILD_PYTHON "Build the lisn Python package (pybind11)" ${PROJECT_IS_TOP_LEVEL})
if(LISN_BUILD_PYTHON)
  # Debian's python3, where python3-numpy and python3-pytest are, unless a virtualenv is active
  # or -DPython3_EXECUTABLE says otherwise (a pyenv shim first on PATH has neither).
  if(NOT DEFINED Python3_EXECUTABLE AND NOT DEFINED ENV{VIRTUAL_ENV} AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 2.10 REQUIRED CONFIG)
  set(LISN_PYTHON_BUILD_DIR ${CMAKE_BINARY_DIR}/python)
  if(EXISTS /usr/lib/python3/dist-packages)  # Debian: site-packages is not on its path
    set(_lisn_site dist-packages)
  else()
    set(_lisn_site site-packages)
  endif()
  set(LISN_PYTHON_INSTALL_DIR "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/${_lisn_site}" CACHE STRING
      "Where `cmake --install` puts the lisn package, relative to the prefix")
  add_subdirectory(src/python)
endif()

if(LISN_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
option(LISN_BUILD_TOOLS "Build the command-line tools and benchmarks" ${PROJECT_IS_TOP_LEVEL})
if(LISN_BUILD_TOOLS)
  add_subdirectory(tools)
endif()

if(LISN_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# The libFuzzer targets (tests/fuzz/README.md): clang only, built by the fuzz preset.
option(LISN_BUILD_FUZZERS "Build the libFuzzer targets (needs clang; see the fuzz preset)" OFF)
if(LISN_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()

if(LISN_INSTALL)
  install(DIRECTORY include/lisn sim/include/lisn DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(TARGETS lisn_core lisn_modulation lisn_nav lisn_sim EXPORT lisnTargets)
  install(DIRECTORY tasks/ DESTINATION ${CMAKE_INSTALL_DATADIR}/lisn/tasks FILES_MATCHING PATTERN "*.json" PATTERN "*.md")
  install(EXPORT lisnTargets NAMESPACE lisn:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/lisn)
  set(LISN_TASKS_INSTALL_DIR ${CMAKE_INSTALL_DATADIR}/lisn/tasks)
  configure_package_config_file(cmake/lisnConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/lisnConfig.cmake
    INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/lisn PATH_VARS LISN_TASKS_INSTALL_DIR)
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/lisnConfigVersion.cmake
    COMPATIBILITY SameMinorVersion)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/lisnConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/lisnConfigVersion.cmake
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/lisn)
endif()

# SPDX-License-Identifier: Apache-2.0
# A minimal outside project that uses LISN, built by ctest in two ways (tests/CMakeLists.txt):
# the controller alone (lisn::core), the navigator (lisn::nav) and an episode of the installed
# tasks on the simulator (lisn::sim).
cmake_minimum_required(VERSION 3.25)
project(lisn_consumer LANGUAGES CXX)

set(LISN_CONSUMER_MODE "find_package" CACHE STRING "find_package or add_subdirectory")
if(LISN_CONSUMER_MODE STREQUAL "add_subdirectory")
  add_subdirectory(${LISN_SOURCE_DIR} ${CMAKE_BINARY_DIR}/lisn)
  set(tasks_dir ${LISN_SOURCE_DIR}/tasks)
else()
  find_package(lisn REQUIRED)
  set(tasks_dir ${lisn_TASKS_DIR})
endif()

add_executable(lisn_consumer main.cpp)
target_link_libraries(lisn_consumer PRIVATE lisn::core lisn::nav lisn::sim)
target_compile_definitions(lisn_consumer PRIVATE CONSUMER_TASKS_DIR="${tasks_dir}")

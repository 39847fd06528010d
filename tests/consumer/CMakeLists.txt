# SPDX-License-Identifier: Apache-2.0
# A minimal outside project that uses LISN, built by ctest in two ways (tests/CMakeLists.txt).
cmake_minimum_required(VERSION 3.25)
project(lisn_consumer LANGUAGES CXX)

set(LISN_CONSUMER_MODE "find_package" CACHE STRING "find_package or add_subdirectory")
if(LISN_CONSUMER_MODE STREQUAL "add_subdirectory")
  add_subdirectory(${LISN_SOURCE_DIR} ${CMAKE_BINARY_DIR}/lisn)
else()
  find_package(lisn REQUIRED)
endif()

add_executable(lisn_consumer main.cpp)
target_link_libraries(lisn_consumer PRIVATE lisn::core)

# SPDX-License-Identifier: Apache-2.0
# lisn::sim — the deterministic Box2D simulator, task loading, the episode runner. One client
# of the library: it drives the same navigator a robot would. Box2D and nlohmann-json stay
# private: no public header includes them.
add_library(lisn_sim STATIC
  src/world.cpp src/pedestrians.cpp src/lidar.cpp src/task_loader.cpp src/episode.cpp src/image.cpp src/camera.cpp
  src/perception.cpp src/scene_vocabulary.cpp src/feasibility.cpp src/json_io.cpp src/plots.cpp src/bench_summary.cpp src/results.cpp src/run_journal.cpp src/bench_options.cpp
  src/bench_runner.cpp src/bench_main.cpp)
add_library(lisn::sim ALIAS lisn_sim)
set_target_properties(lisn_sim PROPERTIES EXPORT_NAME sim POSITION_INDEPENDENT_CODE ON)
target_include_directories(lisn_sim PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(lisn_sim PUBLIC lisn_nav PRIVATE box2d::box2d nlohmann_json::nlohmann_json PkgConfig::STB
                      $<BUILD_INTERFACE:lisn_warnings>)
target_compile_definitions(lisn_sim PRIVATE
  LISN_VERSION="${PROJECT_VERSION}")

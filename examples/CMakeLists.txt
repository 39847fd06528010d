# SPDX-License-Identifier: Apache-2.0
add_executable(toy_controller toy_controller.cpp)
target_link_libraries(toy_controller PRIVATE lisn::core lisn_warnings)
add_executable(run_episode run_episode.cpp)
target_link_libraries(run_episode PRIVATE lisn::sim lisn_warnings)
add_executable(custom_modulator custom_modulator.cpp)
target_link_libraries(custom_modulator PRIVATE lisn::sim lisn_warnings)
add_executable(robot_loop robot_loop.cpp)
target_link_libraries(robot_loop PRIVATE lisn::nav lisn_warnings)

# SPDX-License-Identifier: Apache-2.0
# The `lisn` Python package: the _lisn extension (pybind11) and the pure-Python modules around
# it, laid out in ${CMAKE_BINARY_DIR}/python so that PYTHONPATH=build/<preset>/python imports it.
pybind11_add_module(lisn_python MODULE module.cpp env.cpp modulator.cpp bench.cpp)
set_target_properties(lisn_python PROPERTIES OUTPUT_NAME _lisn
                      LIBRARY_OUTPUT_DIRECTORY ${LISN_PYTHON_BUILD_DIR}/lisn)
target_link_libraries(lisn_python PRIVATE lisn_sim lisn_warnings)
# pybind11's own headers are not ours to warn about.
target_include_directories(lisn_python SYSTEM PRIVATE ${pybind11_INCLUDE_DIRS})

set(LISN_PYTHON_SOURCES lisn/__init__.py lisn/rewards.py lisn/gym.py lisn/perf.py)
foreach(f IN LISTS LISN_PYTHON_SOURCES)
  configure_file(${f} ${LISN_PYTHON_BUILD_DIR}/${f} COPYONLY)
endforeach()

if(LISN_INSTALL)
  install(TARGETS lisn_python LIBRARY DESTINATION ${LISN_PYTHON_INSTALL_DIR}/lisn)
  install(FILES ${LISN_PYTHON_SOURCES} DESTINATION ${LISN_PYTHON_INSTALL_DIR}/lisn)
endif()

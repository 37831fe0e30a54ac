cmake_minimum_required(VERSION 3.0.2)
project(sinav_core)

find_package(catkin REQUIRED)
catkin_python_setup()

# Sourcing devel/setup.bash puts the interpreter catkin was configured with (the project's venv)
# first on PATH, so `rosrun` / `roslaunch` nodes (#!/usr/bin/env python3) see the PyPI packages.
catkin_add_env_hooks(50.sinav_python SHELLS sh DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/env-hooks)

catkin_package(CATKIN_DEPENDS sinav_msgs)

file(GLOB _sinav_nodes ${CMAKE_CURRENT_SOURCE_DIR}/nodes/* ${CMAKE_CURRENT_SOURCE_DIR}/scripts/*)
if(_sinav_nodes)
  catkin_install_python(PROGRAMS ${_sinav_nodes} DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
endif()
install(DIRECTORY launch config models DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

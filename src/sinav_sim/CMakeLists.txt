cmake_minimum_required(VERSION 3.0.2)
project(sinav_sim)

find_package(catkin REQUIRED)
catkin_python_setup()

catkin_package(CATKIN_DEPENDS sinav_msgs)

file(GLOB _sinav_nodes ${CMAKE_CURRENT_SOURCE_DIR}/nodes/*)
if(_sinav_nodes)
  catkin_install_python(PROGRAMS ${_sinav_nodes} DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
endif()
install(DIRECTORY launch DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(DIRECTORY worlds DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

cmake_minimum_required(VERSION 3.0.2)
project(sinav_msgs)

find_package(catkin REQUIRED COMPONENTS message_generation std_msgs geometry_msgs nav_msgs)

add_message_files(FILES
  ObstacleCluster.msg
  ObstacleClusters.msg
  Decision.msg
  FloatGrid.msg
  PolicyGrids.msg
  UserCommand.msg
  Event.msg
  TrackedObstacle.msg
  TrackedObstacles.msg
)

add_service_files(FILES
  ClearCostmaps.srv
  Reset.srv
  Teleport.srv
)

generate_messages(DEPENDENCIES std_msgs geometry_msgs nav_msgs)

catkin_package(CATKIN_DEPENDS message_runtime std_msgs geometry_msgs nav_msgs)

# geographic_msgs where it is not installed: the messages of a geodetic goal that the supervisor
# takes (goal_geo: GeoPoseStamped, waypoints_geo: GeoPath) and the ones they are made of; the
# definitions of ros-geographic-info/geographic_info's ros2 branch (commit 2a0ae99, 1.0.5+).
cmake_minimum_required(VERSION 3.5)
project(geographic_msgs)
include("${AUV_INTERFACES_DIR}/wheel_paths.cmake")

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/GeoPath.msg"
  "msg/GeoPoint.msg"
  "msg/GeoPointStamped.msg"
  "msg/GeoPose.msg"
  "msg/GeoPoseStamped.msg"
  DEPENDENCIES geometry_msgs std_msgs
)

auv_fix_wheel_include_dirs()
ament_package()

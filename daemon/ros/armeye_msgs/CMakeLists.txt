# A ROS 2 package (colcon build) for armeye's messages; not part of armeye's own build.
cmake_minimum_required(VERSION 3.8)
project(armeye_msgs)
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ScanRequest.msg" "msg/ScanResult.msg" "msg/Status.msg"
  DEPENDENCIES std_msgs)
ament_package()

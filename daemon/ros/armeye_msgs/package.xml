<?xml version="1.0"?>
<package format="3">
  <name>armeye_msgs</name>
  <version>0.1.0</version>
  <description>armeye's own messages (scan requests, results, daemon status), so that ROS 2 nodes
    read and write armeyed's topics with no bridge. Field for field the same as
    daemon/idl/armeye_msgs.idl in the armeye repository.</description>
  <maintainer email="armeye@example.com">armeye</maintainer>
  <license>Apache-2.0</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>std_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export><build_type>ament_cmake</build_type></export>
</package>

<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>geographic_msgs</name>
  <version>1.0.5</version>
  <description>
    The part of ROS 2's geographic_msgs that auv_smc_ros's supervisor takes (GeoPoint,
    GeoPointStamped, GeoPose, GeoPoseStamped, GeoPath), built by `python -m auv_smc_ros
    interfaces build` (and the tests) where the real package is not installed. Not for
    installation on a ROS machine (install ros-jazzy-geographic-msgs there).
  </description>
  <!-- catkin_pkg refuses a maintainer e-mail it finds invalid: keep a well-formed one. -->
  <maintainer email="auv-smc-ros@example.org">auv_smc_ros developers</maintainer>
  <license>BSD</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>geometry_msgs</depend>
  <depend>std_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>

<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>auv_smc_ros</name>
  <version>0.1.0</version>
  <description>
    Sliding-mode dynamic positioning and way-point tracking of underactuated AUVs
    (Elmokadem, Zribi and Youcef-Toumi, 2019) on the REMUS 100 model: a pure-numpy core,
    rclpy simulator, controller and supervisor nodes, and MCAP recording and replay.
  </description>
  <maintainer email="auv-smc-ros@example.org">auv_smc_ros developers</maintainer>
  <license>Apache-2.0</license>

  <!-- Every import of the package and of its tests, by rosdep key; test/test_package_deps.py
       checks this list against the code. -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <!-- the Nav2 actions (imported when installed) and the lifecycle nodes' bond with Nav2's
       lifecycle_manager (bond_core's messages) -->
  <exec_depend>nav2_msgs</exec_depend>
  <exec_depend>bond</exec_depend>
  <!-- the supervisor's geodetic goals (goal_geo, waypoints_geo; imported when installed) -->
  <exec_depend>geographic_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-pymap3d</exec_depend>
  <!-- the compiled batch kernel (optional at run time: the numpy batch without it) -->
  <exec_depend>python3-numba</exec_depend>
  <!-- Not rosdep keys (rosdistro has none): mcap, zstandard and lz4 (bags: setup.py's extra
       "bags"), dask, distributed and pyarrow (campaigns on a cluster, Parquet: the extra
       "campaign"), cloudpickle (tests: the extra "test"). Install them with pip (README,
       "Installing on a ROS machine"); test/test_package_deps.py checks every key here against
       rosdistro's list (test/data/rosdep_keys.txt). -->

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-rosbags-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

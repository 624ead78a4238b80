<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>flutter_ros</name>
  <version>0.1.0</version>
  <description>Nonlinear aeroelastic missile-fin simulator (slender wing/body, hinge freeplay) for ROS 2 Jazzy: the sim node, an MCAP recorder/reader and analysis tools.</description>
  <maintainer email="flutter-ros@example.org">flutter_ros developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <!-- /robot_description from urdf/flutter_fin.urdf.xacro -->
  <exec_depend>xacro</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- the MCAP library (PyPI "mcap") and its zstd and lz4 compression -->
  <exec_depend>python3-mcap</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>
  <exec_depend>python3-lz4</exec_depend>
  <!-- the bag reader's dynamic decoder for messages without an rclpy type (PyPI "mcap-ros2-support") -->
  <exec_depend>python3-mcap-ros2-support</exec_depend>
  <!-- the Foxglove WebSocket server of the sim and the replay (PyPI "foxglove-sdk") -->
  <exec_depend>python3-foxglove-sdk</exec_depend>
  <!-- figures and bag reports (the "plot" extra of setup.py) -->
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

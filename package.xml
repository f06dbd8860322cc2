<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>choirbot</name>
  <version>0.1.0</version>
  <description>
    Distributed control of robot teams over ROS 2 in the style of ChoiRbot: per-robot guidance
    and controller nodes, a neighbour communicator, formation-control examples and a pybullet
    TurtleBot3 world standing in for Gazebo.
  </description>
  <maintainer email="choirbot@example.org">choirbot developers</maintainer>
  <license>GPL-3.0-only</license>

  <depend>rclpy</depend>
  <depend>geometry_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>rosgraph_msgs</depend>
  <depend>builtin_interfaces</depend>
  <depend>choirbot_interfaces</depend>
  <depend>tf2_msgs</depend>
  <depend>visualization_msgs</depend>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- clarabel (the MPC's QP solver) comes from PyPI: rosdep knows no key for it
       (docs/colcon.md) -->
  <!-- pybullet, mcap, imageio-ffmpeg, foxglove-sdk, dask[distributed] and pyarrow (sweeps) come
       from pip (docs/colcon.md) -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

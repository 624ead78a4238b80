<?xml version="1.0"?>
<!-- The fin as a robot description for robot_state_publisher and the controller manager: the body pitches
     (joint alpha) about the pitch axis, the fin rotates relative to the body (joint beta) about its hinge;
     both about +y of the frames fin_body / fin_hinge (x forward, y starboard, z down; docs/node.md).
     xacro flutter_fin.urdf.xacro > flutter_fin.urdf; the sim publishes it on /robot_description with its own
     topic names and limits.max_offset (display.robot_description). -->
<robot name="flutter_fin" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="joint_commands_topic" default="/fin/joint_commands"/>
  <xacro:arg name="joint_states_topic" default="/fin/joint_states"/>
  <xacro:arg name="max_offset" default="0.1"/>
  <!-- beside this file (xacro resolves a relative include from the including file): no package lookup, so
       the pip install's sim expands it without an ament index -->
  <xacro:include filename="flutter_fin.ros2_control.xacro"/>

  <!-- world: REP-103 (x forward, y left, z up), what RViz and Foxglove draw upright; fin_base: the sim's frames'
       convention (x forward, y starboard, z down), a half turn about x from it -->
  <link name="world"/>
  <link name="fin_base"/>
  <link name="fin_body"/>
  <link name="fin_hinge"/>
  <joint name="fin_base_frd" type="fixed">
    <parent link="world"/>
    <child link="fin_base"/>
    <origin rpy="3.141592653589793 0 0"/>
  </joint>
  <joint name="alpha" type="revolute">  <!-- body pitch, at the pitch axis x_alpha = 0.5 L -->
    <parent link="fin_base"/>
    <child link="fin_body"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.35" upper="0.35" effort="1e6" velocity="100"/>
  </joint>
  <joint name="beta" type="revolute">  <!-- fin rotation, at the hinge x_beta = 0.9 L, 0.4 L aft of the pitch axis -->
    <parent link="fin_body"/>
    <child link="fin_hinge"/>
    <origin xyz="-0.4 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.35" upper="0.35" effort="1e6" velocity="100"/>
  </joint>

  <xacro:flutter_fin_ros2_control joint_commands_topic="$(arg joint_commands_topic)"
                                  joint_states_topic="$(arg joint_states_topic)"
                                  max_offset="$(arg max_offset)"/>
</robot>

<?xml version="1.0"?>
<!-- ros2_control through joint_state_topic_hardware_interface (ros-controls/topic_based_hardware_interfaces):
     the plugin publishes the position command of joint beta as sensor_msgs/JointState on joint_commands_topic
     (the sim: topics.joint_commands, /fin/joint_commands) and reads the fin's state from joint_states_topic
     (the sim: topics.joint_states, /fin/joint_states). Only beta is listed: the plugin sends every listed
     joint's name but positions only for commanded ones, and the sim refuses a command whose names and
     positions do not pair up. Set-up: docs/node.md, "ros2_control". -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="flutter_fin_ros2_control"
               params="name:=flutter_fin joint_commands_topic:=/fin/joint_commands joint_states_topic:=/fin/joint_states
                       max_offset:=0.1">
    <ros2_control name="${name}" type="system">
      <hardware>
        <plugin>joint_state_topic_hardware_interface/JointStateTopicSystem</plugin>
        <param name="joint_commands_topic">${joint_commands_topic}</param>
        <param name="joint_states_topic">${joint_states_topic}</param>
        <!-- -1: send the command at every update, also while the fin sits at it (lockstep steps on each one) -->
        <param name="trigger_joint_command_threshold">-1</param>
      </hardware>
      <joint name="beta">
        <!-- the actuator position = the centre of the freeplay band [rad]; the sim refuses |value| > limits.max_offset -->
        <command_interface name="position">
          <param name="min">-${max_offset}</param>
          <param name="max">${max_offset}</param>
        </command_interface>
        <!-- state: beta [rad], beta rate [rad/s], hinge moment through the actuator [N m] -->
        <state_interface name="position"/>
        <state_interface name="velocity"/>
        <state_interface name="effort"/>
      </joint>
    </ros2_control>
  </xacro:macro>
</robot>

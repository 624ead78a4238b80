# ros2_control controllers for the fin through joint_state_topic_hardware_interface
# (share/flutter_ros/urdf/flutter_fin.urdf.xacro; docs/node.md, "ros2_control").
# Not named fin_controller: the sim subscribes to /fin_controller/commands itself (topics.commands), and a
# controller of that name would reach the fin twice, directly and through the hardware interface.
controller_manager:
  ros__parameters:
    update_rate: 500  # [Hz] the sim's state rate (time.publish_rate)

    joint_state_broadcaster:
      type: joint_state_broadcaster/JointStateBroadcaster

    fin_position_controller:
      type: position_controllers/JointGroupPositionController

    fin_forward_controller:
      type: forward_command_controller/ForwardCommandController

fin_position_controller:
  ros__parameters:
    joints:
      - beta  # data[0] of /fin_position_controller/commands = actuator position [rad]

fin_forward_controller:
  ros__parameters:
    joints:
      - beta
    interface_name: position  # data[0] of /fin_forward_controller/commands = actuator position [rad]

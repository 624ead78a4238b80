"""``ros2 launch flutter_ros sim_with_ros2_control.launch.py``: the sim driven by ros2_control as hardware.

The sim (sim.launch.py) publishes the fin's URDF (urdf/flutter_fin.urdf.xacro, with its topic names) on
/robot_description, reliable and transient local; Jazzy's controller_manager (ros2_control 4.14 and later) reads
the description from that topic, not from a parameter, and loads joint_state_topic_hardware_interface from its
<ros2_control> tag. The spawner then starts the joint state broadcaster and fin_position_controller
(config/fin_controllers.yaml). Needs ros2_control, ros2_controllers and topic_based_hardware_interfaces installed
(the sim itself does not). The sim's arguments reach it from the command line (sim.launch.py).
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution, PythonExpression
from launch_ros.actions import Node
from launch_ros.descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare


def generate_launch_description() -> LaunchDescription:
    time_mode = LaunchConfiguration("time_mode")
    share = FindPackageShare("flutter_ros")
    use_sim_time = ParameterValue(PythonExpression(["'", time_mode, "' != 'real_time'"]), value_type=bool)
    return LaunchDescription([
        DeclareLaunchArgument("time_mode", default_value="real_time", choices=["real_time", "sim_time", "lockstep"],
                              description="the sim's time.mode (the controller manager follows its clock)"),
        IncludeLaunchDescription(
            PythonLaunchDescriptionSource(PathJoinSubstitution([share, "launch", "sim.launch.py"])),
            launch_arguments={"time_mode": time_mode}.items(),
        ),
        # no robot_description parameter: controller_manager subscribes to the robot_description topic
        Node(package="controller_manager", executable="ros2_control_node", output="screen", emulate_tty=True,
             parameters=[PathJoinSubstitution([share, "config", "fin_controllers.yaml"]),
                         {"use_sim_time": use_sim_time}]),
        Node(package="controller_manager", executable="spawner", output="screen", emulate_tty=True,
             arguments=["joint_state_broadcaster", "fin_position_controller"]),
    ])

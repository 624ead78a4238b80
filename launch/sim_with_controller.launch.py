"""``ros2 launch flutter_ros sim_with_controller.launch.py``: the sim and an example fin controller.

The sim's arguments (sim.launch.py: they reach the included file from the command line) plus
controller (pd_hold or lco_suppressor) and target (the fin angle the controller holds [rad]). The
controller follows the sim's clock (use_sim_time) unless time_mode is real_time.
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
    return LaunchDescription([
        DeclareLaunchArgument("controller", default_value="pd_hold", choices=["pd_hold", "lco_suppressor"],
                              description="example controller (ros2 run flutter_ros <controller>)"),
        DeclareLaunchArgument("target", default_value="0.0", description="fin angle the controller holds [rad]"),
        DeclareLaunchArgument("time_mode", default_value="real_time", choices=["real_time", "sim_time", "lockstep"],
                              description="the sim's time.mode"),
        IncludeLaunchDescription(
            PythonLaunchDescriptionSource(PathJoinSubstitution([FindPackageShare("flutter_ros"), "launch",
                                                                "sim.launch.py"])),
            launch_arguments={"time_mode": time_mode}.items(),  # the others reach it from the command line
        ),
        Node(
            package="flutter_ros",
            executable=LaunchConfiguration("controller"),
            output="screen",
            emulate_tty=True,
            parameters=[{
                "target": ParameterValue(LaunchConfiguration("target"), value_type=float),
                "use_sim_time": ParameterValue(PythonExpression(["'", time_mode, "' != 'real_time'"]),
                                               value_type=bool),
            }],
        ),
    ])

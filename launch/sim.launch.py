"""``ros2 launch flutter_ros sim.launch.py``: the fin sim with its params file.

Arguments (``ros2 launch flutter_ros sim.launch.py --show-args``): params_file, time_mode, speed,
real_time_factor, record, record_folder, monitor (the live response monitor node). A value given here
wins over the params file's.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution, PythonExpression
from launch_ros.actions import Node
from launch_ros.descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription([
        DeclareLaunchArgument(
            "params_file",
            default_value=PathJoinSubstitution([FindPackageShare("flutter_ros"), "msg_config", "sim.yaml"]),
            description="sim parameters (the format of share/flutter_ros/msg_config/sim.yaml)"),
        DeclareLaunchArgument("time_mode", default_value="real_time", choices=["real_time", "sim_time", "lockstep"],
                              description="time.mode: real_time, sim_time (publishes /clock) or lockstep"),
        DeclareLaunchArgument("speed", default_value="130.0", description="flight.speed at start-up [m/s]"),
        DeclareLaunchArgument("real_time_factor", default_value="1.0",
                              description="time.real_time_factor (sim_time mode): sim s per wall s, 0 = flat out"),
        DeclareLaunchArgument("record", default_value="true", choices=["true", "false"],
                              description="record.enabled: record the run to an MCAP bag"),
        DeclareLaunchArgument("record_folder", default_value="bags", description="record.folder: where the bags go"),
        DeclareLaunchArgument("monitor", default_value="true", choices=["true", "false"],
                              description="also run the response monitor (/fin/response, /diagnostics)"),
        Node(
            package="flutter_ros",
            executable="response_monitor",
            output="screen",
            emulate_tty=True,
            condition=IfCondition(LaunchConfiguration("monitor")),
            parameters=[{"use_sim_time": ParameterValue(PythonExpression(["'", LaunchConfiguration("time_mode"),
                                                                          "' != 'real_time'"]), value_type=bool)}],
        ),
        Node(
            package="flutter_ros",
            executable="sim",
            name="flutter_sim",
            output="screen",
            emulate_tty=True,
            parameters=[
                LaunchConfiguration("params_file"),
                {
                    "time.mode": LaunchConfiguration("time_mode"),
                    "flight.speed": ParameterValue(LaunchConfiguration("speed"), value_type=float),
                    "time.real_time_factor": ParameterValue(LaunchConfiguration("real_time_factor"), value_type=float),
                    "record.enabled": ParameterValue(LaunchConfiguration("record"), value_type=bool),
                    "record.folder": LaunchConfiguration("record_folder"),
                },
            ],
        ),
    ])

"""``ros2 launch flutter_ros sim.launch.py``: the fin sim with its params file, and the response monitor.

Arguments (``ros2 launch flutter_ros sim.launch.py --show-args``): params_file, time_mode, speed,
real_time_factor, record, record_folder, foxglove (serve Foxglove's WebSocket protocol), foxglove_port (empty:
the params file's value; given: it wins over the file), monitor (also run the live response monitor node).
"""

from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

#: launch argument → the sim parameter it sets, and that parameter's type.
PARAMETER_ARGUMENTS = {
    "time_mode": ("time.mode", str),
    "speed": ("flight.speed", float),
    "real_time_factor": ("time.real_time_factor", float),
    "record": ("record.enabled", bool),
    "record_folder": ("record.folder", str),
    "foxglove": ("foxglove.enabled", bool),
    "foxglove_port": ("foxglove.port", int),
}


def _sim_node(context: LaunchContext) -> list[Node]:
    overrides = {}
    for argument, (parameter, value_type) in PARAMETER_ARGUMENTS.items():
        value = LaunchConfiguration(argument).perform(context)
        if value:  # empty: leave the params file's value
            overrides[parameter] = value == "true" if value_type is bool else value_type(value)
    return [Node(package="flutter_ros", executable="sim", name="flutter_sim", output="screen", emulate_tty=True,
                 parameters=[LaunchConfiguration("params_file"), overrides])]


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription([
        DeclareLaunchArgument(
            "params_file",
            default_value=PathJoinSubstitution([FindPackageShare("flutter_ros"), "msg_config", "sim.yaml"]),
            description="sim parameters (the format of share/flutter_ros/msg_config/sim.yaml)"),
        DeclareLaunchArgument("time_mode", default_value="real_time", choices=["real_time", "sim_time", "lockstep"],
                              description="time.mode: real_time, sim_time (publishes /clock) or lockstep"),
        DeclareLaunchArgument("speed", default_value="",
                              description="flight.speed at start-up [m/s] (empty: the params file's)"),
        DeclareLaunchArgument("real_time_factor", default_value="",
                              description="time.real_time_factor (sim_time mode): sim s per wall s, 0 = flat out "
                                          "(empty: the params file's)"),
        DeclareLaunchArgument("record", default_value="", choices=["", "true", "false"],
                              description="record.enabled: record the run to an MCAP bag (empty: the params file's)"),
        DeclareLaunchArgument("record_folder", default_value="",
                              description="record.folder: where the bags go (empty: the params file's)"),
        DeclareLaunchArgument("foxglove", default_value="", choices=["", "true", "false"],
                              description="foxglove.enabled: serve the Foxglove WebSocket protocol on localhost "
                                          "(empty: the params file's)"),
        DeclareLaunchArgument("foxglove_port", default_value="",
                              description="foxglove.port (default 8765; empty: the params file's)"),
        DeclareLaunchArgument("monitor", default_value="true", choices=["true", "false"],
                              description="also run the response monitor (/fin/response, /diagnostics)"),
        Node(package="flutter_ros", executable="response_monitor", output="screen", emulate_tty=True,
             condition=IfCondition(LaunchConfiguration("monitor"))),
        OpaqueFunction(function=_sim_node),
    ])

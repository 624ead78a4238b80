"""``ros2 launch flutter_ros replay.launch.py bag:=<bag>``: republish a recorded bag on its topics.

Arguments: bag (required), rate (playback speed factor), clock (publish /clock from the bag's time, for
nodes with use_sim_time), loop, start_offset [s], delay [s], foxglove (serve Foxglove's WebSocket protocol with
its playback controls), foxglove_port.
"""

from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def _replay_node(context: LaunchContext) -> list[Node]:
    arguments = [LaunchConfiguration("bag").perform(context),
                 "--rate", LaunchConfiguration("rate").perform(context),
                 "--start-offset", LaunchConfiguration("start_offset").perform(context),
                 "--delay", LaunchConfiguration("delay").perform(context)]
    if IfCondition(LaunchConfiguration("clock")).evaluate(context):
        arguments.append("--clock")
    if IfCondition(LaunchConfiguration("loop")).evaluate(context):
        arguments.append("--loop")
    if IfCondition(LaunchConfiguration("foxglove")).evaluate(context):
        arguments += ["--foxglove", "--foxglove-port", LaunchConfiguration("foxglove_port").perform(context)]
    return [Node(package="flutter_ros", executable="replay", name="flutter_ros_replay", output="screen",
                 emulate_tty=True, arguments=arguments)]


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription([
        DeclareLaunchArgument("bag", description="bag directory or .mcap file"),
        DeclareLaunchArgument("rate", default_value="1.0", description="playback speed factor (2.0: twice as fast)"),
        DeclareLaunchArgument("clock", default_value="true", choices=["true", "false"],
                              description="publish /clock from the bag's time"),
        DeclareLaunchArgument("loop", default_value="false", choices=["true", "false"],
                              description="play again from the start until interrupted"),
        DeclareLaunchArgument("start_offset", default_value="0.0", description="skip the bag's first seconds [s]"),
        DeclareLaunchArgument("delay", default_value="1.0",
                              description="wait before the first message [s] (discovery)"),
        DeclareLaunchArgument("foxglove", default_value="false", choices=["true", "false"],
                              description="serve the Foxglove WebSocket protocol on localhost, with playback controls"),
        DeclareLaunchArgument("foxglove_port", default_value="8765", description="the Foxglove server's port"),
        OpaqueFunction(function=_replay_node),
    ])

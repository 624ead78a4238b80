"""``ros2 launch flutter_ros replay.launch.py bag:=<bag>``: republish a recorded bag on its topics.

Arguments: bag (required), rate (playback speed factor), clock (publish /clock from the bag's time, for
nodes with use_sim_time), loop, start_offset [s], delay [s].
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
        OpaqueFunction(function=_replay_node),
    ])

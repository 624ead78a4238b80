"""The sim's ROS interface by name, as :mod:`flutter_ros.fin.topics` defines it (no rclpy there, so that the
core's fin-run reader and the layouts read it without ROS); the ROS side may import the names from here."""

from flutter_ros.fin.topics import *  # noqa: F403
from flutter_ros.fin.topics import __all__  # noqa: F401

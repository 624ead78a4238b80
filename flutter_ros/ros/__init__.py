"""The thin ROS 2 layer of flutter_ros: nodes that wire topics, timers and parameters to plain objects."""

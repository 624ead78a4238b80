"""The fin in SI units for a live run: the simulation adapter, the command gate and the pacing of a real-time
loop (no ROS)."""

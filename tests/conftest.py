"""Session-wide test environment: one BLAS thread (tiny matrices oversubscribe the cores otherwise) and
ROS 2 discovery kept on the loopback interface. Set before anything imports numpy or rclpy."""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

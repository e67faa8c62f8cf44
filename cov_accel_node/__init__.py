"""The cov_accel ROS 2 node and its tools."""

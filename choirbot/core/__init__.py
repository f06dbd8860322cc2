"""The numpy core: control laws, the unicycle map, graphs and rigidity, integrators,
metrics and scenarios. Nothing here imports rclpy, so all of it is tested and reused
without ROS."""

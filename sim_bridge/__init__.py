"""pybullet stand-in for Gazebo: TurtleBot3 Burgers driven by cmd_vel, publishing odom."""

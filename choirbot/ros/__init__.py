"""The ROS 2 layer every node shares: the lean base node and executor, typed
parameters, pose reception, QoS and the Fast DDS profile, and how processes spin and
shut down."""

"""History depth of the toolbox's publishers (QoS otherwise the ROS defaults: reliable, volatile).

A reliable writer only retransmits what is still in its history. With the last 100
samples kept, a subscriber that falls up to 100 messages behind (a recorder or a remote
agent on a loaded machine, about 1 s at 100 Hz) still receives every message; depth
does not affect QoS compatibility, so any ROS 2 subscriber matches as before.
"""

PUBLISHER_DEPTH = 100

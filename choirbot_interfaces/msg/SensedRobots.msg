# The robots one robot senses within its sensing range: what a range sensor, a lidar
# tracker or motion capture would report. The simulator publishes it on
# /<namespace>/sensed_robots; the safety filter (choirbot.safety) reads it.

# stamp: when the robots were sensed; frame_id: the frame of poses and velocities
# (the team's shared frame).
std_msgs/Header header
# Sensing range (m): robots further away (centre to centre) are not listed.
float64 range
# Each sensed robot's name (its namespace, or a tracker's id), its pose (centre and
# heading; a unicycle's filter projects a point ahead of its axle) and its velocity
# (m/s), in header.frame_id; the three arrays have one entry per robot.
string[] names
geometry_msgs/Pose[] poses
geometry_msgs/Vector3[] velocities

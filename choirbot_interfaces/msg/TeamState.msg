# Every robot of a simulated team at one step, in one message: what a watcher of the
# whole team (the runner's monitor) needs, instead of every robot's odometry at every
# step. The simulator publishes it on /team/state (parameter team_state_rate_hz).

# stamp: the step's sim time; frame_id: the frame of the poses (the world's).
std_msgs/Header header
# Each robot's name (its namespace); every array below has one entry per robot.
string[] names
# Position (m) and heading (rad).
float64[] x
float64[] y
float64[] yaw
# Velocity in the body frame, as the robot's odometry twist: forward and sideways
# (m/s; sideways is zero but for integrators) and the turn rate (rad/s).
float64[] v
float64[] vy
float64[] w
# Height (m) and climb rate (m/s, world frame): zero for ground robots; a flyer's.
float64[] z
float64[] vz

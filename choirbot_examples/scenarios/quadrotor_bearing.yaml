# ChoiRbot's quadrotor bearing formation (its quadrotorbearingformationcontrol example):
# four Crazyflie 2.x quadrotors take off to 1 m; two leaders hover where they are, and
# the two followers take the places the desired bearings of a square fix, each
# computing an acceleration from its neighbours' positions and velocities
# (u_i = -sum_j P_ij [kp (p_i - p_j) + kd (v_i - v_j)], kp = 1, kd = 5); then they land.
# The run ends once both followers are within 5 cm of their places, in 3-D, for 2 s.
name: quadrotor_bearing
robot: crazyflie

# ChoiRbot's launch file: its communication matrix, leaders 0 and 1.
graph:
  adjacency:
    - [0, 1, 0, 1]
    - [1, 0, 1, 1]
    - [0, 1, 0, 1]
    - [1, 1, 1, 0]
leaders: [0, 1]
# Its square: the bearings of (-1, -1), (1, -1), (1, 1), (-1, 1), at one height.
target:
  positions: [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]]
# Its start: leaders at (1, 0) and (2, 0); followers np.random.seed(3); 2.0 * rand(2, 2).
initial:
  positions: [[1.0, 0.0], [2.0, 0.0], [1.101595805149151, 1.4162956452362097], [0.5818094778258887, 1.021655210395326]]
takeoff_height_m: 1.0    # its altitude

guidance:
  class: choirbot.guidance:BearingFormationGuidance
  rate_hz: 50.0           # ChoiRbot's is 100: half the steps for the same flight
  parameters:
    kp: 1.0
    kd: 5.0

duration_s: 60.0

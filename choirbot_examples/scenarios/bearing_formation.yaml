# ChoiRbot's bearing-based formation control (bearingformationcontrol.launch.py): four
# double integrators take the bearings of a square. Followers apply the acceleration
# u_i = -sum_j P_ij [kp (p_i - p_j) + kd (v_i - v_j)], P_ij = I - g_ij g_ij^T, g_ij the
# unit bearing from i to j in the target; the leaders stand still and so fix the
# formation's scale and place.
name: bearing_formation
robot: double_integrator

# The square whose bearings the team takes (its size does not matter: the leaders
# 1 m apart make the formation half of it).
target:
  positions: [[-1, -1], [1, -1], [1, 1], [-1, 1]]

graph:
  adjacency:
    - [0, 1, 0, 1]
    - [1, 0, 1, 1]
    - [0, 1, 0, 1]
    - [1, 1, 1, 0]

leaders: [0, 1]

# The launch file's start for seed 3: leaders at (1, 0) and (2, 0); followers at
# 2.0 * np.random.rand(2, 2) after np.random.seed(3). tests/test_examples.py draws them
# again and compares.
initial:
  positions:
    - [1.0, 0.0]
    - [2.0, 0.0]
    - [1.101595805149151, 1.4162956452362097]
    - [0.5818094778258887, 1.021655210395326]

guidance:
  class: choirbot.guidance:BearingFormationGuidance
  rate_hz: 100.0
  parameters:
    kp: 1.0                       # 1/s^2
    kd: 5.0                       # 1/s
    # bearings: per agent, its unit bearing to every agent (N rows of 3 numbers, zero
    # where there is no edge); without it, the target's, which the toolbox computes.

# Converged: every follower within 0.05 m of where the bearings and the leaders put it
# (the law's metric), for 2 s of sim time.
duration_s: 60.0

# Distributed MPC in the plane: four single integrators regulated to the corners of a
# square, each coordinate of each state (its position less its goal) kept within
# 1.5 m of every other robot's (|x_i - x_j| <= 1.5, the coupling of ChoiRbot's example
# in two coordinates), |x_i| <= 5, |u_i| <= 0.3. As the coupling holds and the goals
# are 2 m apart in x or y, no two robots come within 0.5 m. Planning as mpc.yaml's.
name: mpc_planar
robot: single_integrator

graph:
  adjacency:
    - [0, 1, 0, 1]
    - [1, 0, 1, 0]
    - [1, 1, 0, 1]
    - [1, 0, 1, 0]
# Their states at the start, [3.45, 2.45], [2.0, 1.2], [2.4, 1.0], [2.1, 1.5]: 1.45 m
# apart in x (agents 0 and 1) and in y (agents 0 and 2), near what the coupling allows.
initial:
  positions: [[2.45, 1.45], [3.0, 0.2], [3.4, 2.0], [1.1, 2.5]]

guidance:
  class: choirbot.guidance:MpcGuidance
  rate_hz: 10.0
  parameters:
    dimension: 2
    goals: [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]
    horizon: 10
    sample_s: 1.0
    x_max: 5.0
    u_max: 0.3
    coupling: 1.5
    q: [[1.0, 0.0], [0.0, 2.0]]   # y weighed twice x
    r: [[1.0, 0.0], [0.0, 1.0]]

duration_s: 40.0

# ChoiRbot's distributed MPC example (Richards and How, 2007): four single integrators
# regulate their x to the origin, |x_i| <= 10, |u_i| <= 0.5, every pair within 2 of
# each other (|x_i - x_j| <= 2), Q = R = 1, a horizon of 10 samples of 1 s, the plans
# continued by the LQR terminal controller. Every second the robots plan in label
# order, each solving its own QP (Clarabel) against the others' latest plans, passed
# down the ring; every agent sends its plan to agent 0. Each robot keeps to its lane
# (its y); the run ends once every x is within 5 cm of the origin for 2 s.
name: mpc
robot: single_integrator

# ChoiRbot's launch file: disropt's ring_graph(4), and every agent sending to agent 0
# (adjacency[j][i] = 1: j sends to i).
graph:
  adjacency:
    - [0, 1, 0, 1]
    - [1, 0, 1, 0]
    - [1, 1, 0, 1]
    - [1, 0, 1, 0]
# ChoiRbot's start: np.random.seed(10); x = np.random.uniform(5, 5.5, 4); each on a lane.
initial:
  positions: [[5.385660321633373, 0.0], [5.0103759746797, 0.4], [5.316824117463137, 0.8], [5.374401941269306, 1.2]]

guidance:
  class: choirbot.guidance:MpcGuidance
  rate_hz: 10.0            # ten rounds a sample: four agents' turns, then the input held
  parameters:
    dimension: 1           # x only
    horizon: 10            # samples
    sample_s: 1.0
    x_max: 10.0            # m
    u_max: 0.5             # m/s
    coupling: 2.0          # m
    q: [[1.0]]
    r: [[1.0]]

duration_s: 40.0

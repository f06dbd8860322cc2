# The seed's flagship (ChoiRbot's formationcontrol.launch.py): six TurtleBot3s form a
# regular hexagon of side L. Adjacent and opposite robots are neighbours (adjacency
# rows alternate 0 1 0 1 0 1 / 1 0 1 0 1 0), desired distances L and 2L.
#
# This graph is NOT infinitesimally rigid at the hexagon (rigidity-matrix rank 8 of
# 2N-3 = 9): robots can meet all nine distances and still stop in a distorted
# hexagon. hexagon_rigid.yaml adds one short diagonal.
name: hexagon
robot: turtlebot3_burger

target:
  hexagon: {side: 3.0}            # m; corners (-b, a), (0, 2a), (b, a), (b, -a), (0, -2a), (-b, -a)

graph:
  adjacency:
    - [0, 1, 0, 1, 0, 1]
    - [1, 0, 1, 0, 1, 0]
    - [0, 1, 0, 1, 0, 1]
    - [1, 0, 1, 0, 1, 0]
    - [0, 1, 0, 1, 0, 1]
    - [1, 0, 1, 0, 1, 0]

# Start: the target perturbed by np.random.seed(seed); uniform(-a, a, (N, 3)), with
# a = amplitude_m (default for a hexagon: L / 3). Or give "positions: [[x, y], ...]".
initial:
  perturbation: {seed: 1}

# The law: a guidance class ("module:Class"; a module next to this file is found
# first), its rate, and its parameters (checked against the class before the run).
guidance:
  class: choirbot.guidance:FormationControlGuidance
  rate_hz: 100.0
  parameters:
    gain: 0.1                     # 1/(m^2 s)
    # weights: the desired distance of every edge, an N x N matrix in metres (0 where
    # there is no edge); without it, the target's edge lengths.

# A TurtleBot3 needs a controller from velocity to cmd_vel; by default
# choirbot.controller:UnicycleVelocityController with its default gains.

tolerance_m: 0.05                 # converged: max edge error (the law's metric) under this ...
hold_s: 2.0                       # ... for this many seconds of sim time
duration_s: 120.0                 # give up after this many seconds of sim time

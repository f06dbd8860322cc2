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

# Desired distance of every edge: "from_target" (edge lengths of the target), or an
# N x N matrix in metres (0 where there is no edge).
distances: from_target

# Start: the target perturbed by np.random.seed(seed); uniform(-a, a, (N, 3)), with
# a = amplitude_m (default for a hexagon: L / 3). Or give "positions: [[x, y], ...]".
initial:
  perturbation: {seed: 1}

gain: 0.1                         # 1/(m^2 s)
guidance_rate_hz: 100.0
tolerance_m: 0.05                 # converged: max edge error under this ...
hold_s: 2.0                       # ... for this many seconds of sim time
duration_s: 120.0                 # give up after this many seconds of sim time

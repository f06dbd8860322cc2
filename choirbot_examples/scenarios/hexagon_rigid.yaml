# The seed's hexagon made infinitesimally rigid by one short diagonal (agents 1-3,
# length sqrt(3) L): rigidity-matrix rank 9 = 2N-3 at the target, so near the target
# meeting every distance means reaching the hexagon itself (up to rotation,
# translation and mirror). Rigidity is local: the graph is not redundantly rigid.
# A tighter tolerance than the seed's, since here the edge error bounds the shape error.
name: hexagon_rigid
robot: turtlebot3_burger

target:
  hexagon: {side: 3.0}

graph:
  edges: [[0, 1], [1, 2], [2, 3], [3, 4], [4, 5], [5, 0],   # sides
          [0, 3], [1, 4], [2, 5],                           # long diagonals
          [1, 3]]                                           # one short diagonal

initial:
  perturbation: {seed: 1}

guidance:
  class: choirbot.guidance:FormationControlGuidance
  rate_hz: 100.0
  parameters: {gain: 0.1}

tolerance_m: 0.02
hold_s: 2.0
duration_s: 120.0

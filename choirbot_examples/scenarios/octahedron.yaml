# The flagship's distance-based formation law in 3-D: six Crazyflie 2.x quadrotors
# take off from the floor, each to its own height, and form a regular octahedron
# (vertices 0.6 m from its centre: edges of 0.85 m) with every robot talking to every
# other; then they land. The run ends once every edge is within 5 cm of its length
# for 2 s.
name: octahedron
robot: crazyflie

graph: complete
target:
  positions: [[0.6, 0.0, 0.0], [0.0, 0.6, 0.0], [-0.6, 0.0, 0.0], [0.0, -0.6, 0.0], [0.0, 0.0, 0.6], [0.0, 0.0, -0.6]]
initial:
  positions: [[0.8, 0.0], [0.4, 0.69], [-0.4, 0.69], [-0.8, 0.0], [-0.4, -0.69], [0.4, -0.69]]
# Each to its own height: a team level at one height would stay level (the law moves
# each robot along its neighbours' directions).
takeoff_height_m: [1.0, 1.3, 1.1, 1.4, 1.2, 1.5]

guidance:
  class: choirbot.guidance:FormationControlGuidance
  rate_hz: 20.0
  parameters:
    gain: 0.5

duration_s: 40.0

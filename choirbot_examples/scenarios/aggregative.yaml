# ChoiRbot's multi-robot surveillance by aggregative optimisation: six single
# integrators, each drawn to its own intruder while the team's barycentre protects a
# target. Each robot knows only its own intruder; it tracks the barycentre and the
# gradients' mean with its two neighbours on a ring (aggregative gradient tracking),
# and follows its iterate. The run ends once every robot is within 5 cm of the
# centralised optimum (closed form) for 2 s.
name: aggregative
robot: single_integrator

graph: ring
# Around the target, each on the side of its own intruder.
initial:
  positions: [[1.02, 0.81], [0.9, 0.05], [0.28, -0.06], [-0.05, 0.26], [0.01, 0.85], [0.53, 1.1]]

guidance:
  class: choirbot.guidance:AggregativeGuidance
  rate_hz: 20.0                 # one round per step
  parameters:
    intruders: [[3.0, 2.0], [2.5, -2.0], [-1.0, -3.0], [-3.0, -1.0], [-2.5, 2.5], [0.5, 3.0]]
    target: [0.5, 0.5]
    g_int: 1.0
    g_tgt: 1.0
    g_shape: 0.5
    stepsize: 0.05
    arrival_m: 0.01             # the planner: follow the iterate closely
    max_speed: 0.5              # m/s

duration_s: 60.0

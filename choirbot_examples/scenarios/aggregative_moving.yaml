# ChoiRbot's surveillance with moving intruders: aggregative.yaml's team, cost and
# graph, but each intruder circles its point, 1 m out, once a minute (their phases
# spread round the team, so that the optimal barycentre stays put). Each robot computes
# where its own intruder is; the team tracks the moving optimum. The run ends once
# every robot has stayed within 5 cm of it for 30 s (half a turn); metrics.json's
# "tracking" says how far they were over the run's last half.
name: aggregative_moving
robot: single_integrator

graph: ring
initial:
  positions: [[1.02, 0.81], [0.9, 0.05], [0.28, -0.06], [-0.05, 0.26], [0.01, 0.85], [0.53, 1.1]]

guidance:
  class: choirbot.guidance:AggregativeGuidance
  rate_hz: 20.0
  parameters:
    intruders: [[3.0, 2.0], [2.5, -2.0], [-1.0, -3.0], [-3.0, -1.0], [-2.5, 2.5], [0.5, 3.0]]
    intruder_radius_m: 1.0
    intruder_period_s: 60.0
    target: [0.5, 0.5]
    g_int: 1.0
    g_tgt: 1.0
    g_shape: 0.5
    stepsize: 0.05
    gain: 4.0                   # the planner: follow the moving iterate closely (1/s)
    arrival_m: 0.005
    max_speed: 0.5              # m/s

hold_s: 30.0
duration_s: 60.0

# The surveillance of aggregative.yaml on six TurtleBot3 Burgers: each follows its
# iterate through the unicycle controller, within the Burger's limits.
name: aggregative_turtlebot
robot: turtlebot3_burger

graph: ring
# Around the target, each on the side of its own intruder, facing it.
initial:
  positions: [[1.02, 0.81], [0.9, 0.05], [0.28, -0.06], [-0.05, 0.26], [0.01, 0.85], [0.53, 1.1]]
  yaws: [0.533, -0.849, -1.946, -2.737, 2.516, 1.514]

guidance:
  class: choirbot.guidance:AggregativeGuidance
  rate_hz: 20.0
  parameters:
    intruders: [[3.0, 2.0], [2.5, -2.0], [-1.0, -3.0], [-3.0, -1.0], [-2.5, 2.5], [0.5, 3.0]]
    target: [0.5, 0.5]
    g_int: 1.0
    g_tgt: 1.0
    g_shape: 0.5
    stepsize: 0.05
    arrival_m: 0.02
    max_speed: 0.22             # m/s: the Burger's

controller:
  class: choirbot.controller:UnicycleVelocityController
  parameters:
    linear_gain: 1.0
    angular_gain: 3.0

duration_s: 60.0

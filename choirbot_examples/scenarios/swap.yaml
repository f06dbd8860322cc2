# A crossing: eight TurtleBot3s on a circle of radius 3 m each drive to the antipodal
# point, straight through the centre, with a law that knows nothing of the others
# (go to goal). With the safety filter on (below, or --safety on) every robot keeps
# 0.3 m (centre to centre) from every robot it senses; the symmetric crossing deadlocks
# the filters at the centre, and the keep-right rule turns it into a roundabout.
# With --safety off they collide.
name: swap
robot: turtlebot3_burger

# Goals: the start's antipodes, the start's points in the opposite order.
target:
  positions: [[-3.0, 0.0], [-2.1213203435596424, -2.1213203435596424], [0.0, -3.0],
              [2.1213203435596424, -2.1213203435596424], [3.0, 0.0],
              [2.1213203435596424, 2.1213203435596424], [0.0, 3.0],
              [-2.1213203435596424, 2.1213203435596424]]

# Nobody talks to anybody: the law needs no neighbours, the filters sense each other.
graph:
  edges: []

# On the circle, each facing the centre.
initial:
  positions: [[3.0, 0.0], [2.1213203435596424, 2.1213203435596424], [0.0, 3.0],
              [-2.1213203435596424, 2.1213203435596424], [-3.0, 0.0],
              [-2.1213203435596424, -2.1213203435596424], [0.0, -3.0],
              [2.1213203435596424, -2.1213203435596424]]
  yaws: [3.141592653589793, -2.356194490192345, -1.5707963267948966, -0.7853981633974483, 0.0,
         0.7853981633974483, 1.5707963267948966, 2.356194490192345]

guidance:
  class: choirbot.guidance:GoToGoalGuidance
  rate_hz: 20.0                   # a command every 5 cm of sim time is plenty at 0.22 m/s
  parameters:
    gain: 1.0                     # 1/s
    max_speed: 0.22               # m/s: the Burger's

# Robotarium-like gains: full speed along the heading, brisk turns.
controller:
  class: choirbot.controller:UnicycleVelocityController
  parameters:
    linear_gain: 1.0
    angular_gain: 3.0

# Each robot's safety filter: Robotarium's barrier certificate through a point 5 cm
# ahead of the axle, each robot taking its half of every pair's constraint.
safety:
  distance_m: 0.3                 # centre to centre: 9 cm between footprints (radius 0.105 m)
  gain: 100.0                     # Robotarium's barrier gain
  sensing_radius_m: 1.0           # the range sensor's (the simulator's sensed_robots)

tolerance_m: 0.05                 # converged: every robot within 5 cm of its goal ...
hold_s: 2.0                       # ... for 2 s of sim time
duration_s: 120.0

# ChoiRbot's dynamic task assignment: four TurtleBot3 Burgers, four open tasks at random
# points of [-3, 3]^2, each of which half the robots may serve (ChoiRbot's draw; the
# robot of its slot always may). The team assigns one task to each robot, the total
# distance least, by the distributed simplex, each robot talking to its graph
# neighbours only; a robot that reaches its task reports it served, the table issues a
# new one, and the team solves again. The run ends once 12 tasks are served.
name: task_assignment
robot: turtlebot3_burger

# ChoiRbot's launch file: disropt's binomial_random_graph(4, 0.2, seed=3), and the
# starts np.random.randint(-3, 3) drew next.
graph:
  edges: [[0, 2], [0, 3], [1, 2]]
initial:
  positions: [[-1.0, -1.0], [1.0, 2.0], [1.0, -2.0], [-1.0, -2.0]]

guidance:
  class: choirbot.guidance:TaskAssignmentGuidance
  rate_hz: 20.0                  # one round of the simplex per step
  parameters:
    arrival_m: 0.1               # within 10 cm of its task a robot has served it
    max_speed: 0.22              # m/s: the Burger's

controller:
  class: choirbot.controller:UnicycleVelocityController
  parameters:
    linear_gain: 1.0
    angular_gain: 3.0

# Each robot's safety filter keeps it clear of the others on the way (docs/safety.md).
safety: on

tasks:
  seed: 3
  bounds: [-3.0, 3.0]
  share: 0.5
  serve: 12

duration_s: 600.0

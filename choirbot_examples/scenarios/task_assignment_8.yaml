# Dynamic task assignment on eight TurtleBot3 Burgers over a sparse graph: a ring, so a
# robot hears two others and news takes four hops to cross the team. Eight open tasks
# in [-4, 4]^2, each servable by half the robots (and its slot's robot); the run ends
# once 16 tasks are served.
name: task_assignment_8
robot: turtlebot3_burger

graph: ring
initial:
  positions: [[-3.0, -1.5], [-1.0, -1.5], [1.0, -1.5], [3.0, -1.5],
              [3.0, 1.5], [1.0, 1.5], [-1.0, 1.5], [-3.0, 1.5]]

guidance:
  class: choirbot.guidance:TaskAssignmentGuidance
  rate_hz: 20.0
  parameters:
    arrival_m: 0.1
    max_speed: 0.22

controller:
  class: choirbot.controller:UnicycleVelocityController
  parameters:
    linear_gain: 1.0
    angular_gain: 3.0

safety: on

tasks:
  seed: 8
  bounds: [-4.0, 4.0]
  share: 0.5
  serve: 16

duration_s: 600.0

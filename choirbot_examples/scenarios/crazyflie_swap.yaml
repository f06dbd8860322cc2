# Six Crazyflies on a 1 m circle swap places through its centre, in 3-D: each flies
# straight to the place of the one across (go to goal), at that one's height, so that
# every path crosses the others' at the centre, at 1 m. Each flyer's safety filter
# (on below; --safety off to compare) keeps every pair 0.3 m apart, centre to centre,
# in 3-D; the keep-right rule breaks the deadlock at the centre.
name: crazyflie_swap
robot: crazyflie
takeoff_height_m: [0.8, 1.2, 0.8, 1.2, 0.8, 1.2]

graph:
  edges: []

initial:
  positions: [[1.0, 0.0, 0.0], [0.5, 0.866025, 0.0], [-0.5, 0.866025, 0.0], [-1.0, 0.0, 0.0], [-0.5, -0.866025, 0.0], [0.5, -0.866025, 0.0]]

target:
  positions: [[-1.0, 0.0, 1.2], [-0.5, -0.866025, 0.8], [0.5, -0.866025, 1.2], [1.0, 0.0, 0.8], [0.5, 0.866025, 1.2], [-0.5, 0.866025, 0.8]]

guidance:
  class: choirbot.guidance:GoToGoalGuidance
  rate_hz: 20.0
  parameters:
    gain: 1.0                     # 1/s
    max_speed: 0.3                # m/s

safety:
  distance_m: 0.3                 # centre to centre, in 3-D: 18 cm between the flyers' bodies
  sensing_radius_m: 1.0

tolerance_m: 0.05
hold_s: 2.0
duration_s: 60.0

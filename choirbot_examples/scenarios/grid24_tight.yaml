# Twenty-four TurtleBot3s form a 4 x 6 grid of 1 m spacing (the formation law on a
# triangulated grid graph, rigid) from a tight start: every robot up to 0.45 m from
# its place, neighbours as close as 0.41 m (19 cm between footprints). The safety
# filter (on below; --safety off to compare) keeps every pair 0.3 m apart, centre to
# centre, on the way; here it needs to step in only briefly.
name: grid24_tight
robot: turtlebot3_burger

target:
  grid: {rows: 4, cols: 6, spacing: 1.0}      # m

graph: generated                  # the triangulated grid: rigid, bounded degree

initial:
  perturbation: {seed: 4, amplitude_m: 0.45}

guidance:
  class: choirbot.guidance:FormationControlGuidance
  rate_hz: 20.0
  parameters:
    gain: 0.5                     # 1/(m^2 s): distances of 1 m, so a stronger gain than the hexagon's

safety:
  distance_m: 0.3                 # centre to centre
  sensing_radius_m: 1.0

tolerance_m: 0.05
hold_s: 2.0
duration_s: 120.0

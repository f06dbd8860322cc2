# Robotarium's leader-follower example (rps/examples/leader_follower_static), on four
# TurtleBot3 Burgers: lengths twice the Robotarium's, for robots about twice the size
# of its GRITSbots. The leader (agent 0) drives to its waypoints in turn with a
# saturated position controller and stops at the last; the followers run the
# distance-based formation law u_i = gain * sum_j (|p_j - p_i|^2 - d^2) (p_j - p_i)
# and trail it at distance d.
name: leader_follower
robot: turtlebot3_burger

# Robotarium's graph: follower 1 hears the leader, the followers all hear each other.
# The leader hears follower 1 too (the formation law's graph is undirected), but goes
# only where its waypoints say.
graph:
  edges: [[0, 1], [1, 2], [1, 3], [2, 3]]

leaders: [0]

# Robotarium's start, times 2.
initial:
  positions: [[0.0, 1.0], [1.0, 1.0], [0.6, 0.4], [-0.2, 0.0]]

guidance:
  class: choirbot.guidance:LeaderFollowerGuidance
  rate_hz: 100.0
  parameters:
    gain: 2.5                     # 1/(m^2 s): Robotarium's 10, over 2^2 (the law is cubic in lengths)
    # d = 0.6 m on every edge (Robotarium's 0.3 m, times 2)
    weights:
      - [0.0, 0.6, 0.0, 0.0]
      - [0.6, 0.0, 0.6, 0.6]
      - [0.0, 0.6, 0.0, 0.6]
      - [0.0, 0.6, 0.6, 0.0]
    # Three of Robotarium's four corners (times 2), visited once: the leader stops at
    # the last.
    waypoints: [[-2.0, 1.6], [-2.0, -1.6], [2.0, -1.6]]
    leader_gain: 0.8              # 1/s (Robotarium's)
    leader_speed: 0.2             # m/s
    close_enough: 0.1             # m

# Robotarium's unicycle map drives at the commanded speed along the heading and turns
# briskly; ChoiRbot's defaults (0.5, pi/8) halve the speed and turn slowly, which
# followers in a tight formation cannot afford.
controller:
  class: choirbot.controller:UnicycleVelocityController
  parameters:
    linear_gain: 1.0
    angular_gain: 3.0             # rad/s (clamped to the Burger's 2.84 rad/s)

# Converged: every edge within 0.05 m of d and the leader within 0.05 m of its last
# waypoint (the law's metric), for 2 s of sim time.
duration_s: 150.0

# ChoiRbot's containment example (containment.launch.py): six single integrators on a
# time-varying graph. The leaders (agents i < N/2) stand still; each follower moves
# towards the neighbours it hears, u_i = 0.1 * sum_j (p_j - p_i), and ends inside the
# leaders' convex hull.
name: containment
robot: single_integrator

# The launch file's graph and start, as it draws them for N = 6, seed = 3:
# disropt's binomial_random_graph(6, p=0.2, seed=3) (which seeds numpy's global
# generator, and draws until the graph is connected), then
# np.random.randint(-3, 3, (6, 2)) from the same generator.
# tests/test_examples.py draws them again and compares.
graph:
  adjacency:
    - [0, 0, 0, 1, 0, 0]
    - [0, 0, 0, 0, 1, 0]
    - [0, 0, 0, 0, 0, 1]
    - [1, 0, 0, 0, 0, 1]
    - [0, 1, 0, 0, 0, 1]
    - [0, 0, 1, 1, 1, 0]
  # Every round each agent draws which of its edges are up (probability p, ChoiRbot's
  # edge_prob); an edge carries a message only if both its agents drew it. ChoiRbot
  # draws with an unseeded random.sample: here every draw comes from a generator
  # seeded by (seed, agent, round), so a run repeats exactly.
  time_varying: {p: 0.8, seed: 0}

leaders: [0, 1, 2]

initial:
  positions: [[-3, 2], [-2, -1], [2, -1], [-1, 2], [-1, 1], [0, -2]]

guidance:
  class: choirbot.guidance:ContainmentGuidance
  rate_hz: 100.0
  parameters:
    gain: 0.1                     # 1/s

# Single integrators take the guidance's velocity themselves: no controller.
# Converged: every follower within 0.05 m of the leaders' hull (the law's metric), for
# 2 s of sim time.
duration_s: 60.0

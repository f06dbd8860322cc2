# A thousand single integrators take a 25 x 40 grid, 2 m apart, by displacement-based
# formation control (choirbot.guidance:DisplacementFormationGuidance): each agent knows
# only its own place t_i in the grid, tells its neighbours p_i - t_i, and moves by
# u_i = gain * sum_j ((p_j - t_j) - (p_i - t_i)). Why this law for a large team: its
# parameters are three numbers per agent (a distance-based law's are a row of N
# distances, a million numbers for the team), and it converges from anywhere on any
# connected graph (no rigidity, no local minima). The graph is the generated one of a
# grid target: each robot tied to its grid neighbours and one diagonal (degree at most
# 6). Starts: the grid perturbed by up to 0.5 m. It converges (every edge within 0.05 m
# of the grid's, for 2 s) after 3.8 s of sim time: the start's errors are local, and
# the law's slowest modes (the grid's longest waves) carry little of them.
# docs/examples.md says more of the law; docs/large-teams.md how it runs; docs/speed.md
# what it costs.
name: large_team
robot: single_integrator
target: {grid: {rows: 25, cols: 40, spacing: 2.0}}
graph: generated
initial: {perturbation: {seed: 1, amplitude_m: 0.5}}
guidance:
  class: choirbot.guidance:DisplacementFormationGuidance
  rate_hz: 10.0
  parameters:
    gain: 0.5                     # 1/s
duration_s: 60.0

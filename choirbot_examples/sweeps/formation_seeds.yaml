# The flagship (six TurtleBot3s forming the seed's hexagon) from 20 random starts, for
# three gains: 60 runs. On a laptop: python3 run.py sweep choirbot_examples/sweeps/formation_seeds.yaml
# On a cluster: add --scheduler tcp://HOST:8786 (docs/sweeps.md).
name: formation_seeds
scenario: ../scenarios/hexagon.yaml     # relative to this file

vary:                                   # dotted paths into the scenario file
  guidance.parameters.gain: [0.05, 0.1, 0.2]
  initial.perturbation.seed: {range: [1, 21]}   # 1 to 20

combine: product                        # every combination (or: random, with samples: K)
repeats: 1

options:                                # the runner's, as choirbot run's (docs/running.md)
  layout: single
  duration: 60                          # give up after 60 s of sim time

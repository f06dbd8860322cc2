# The soak on Dask (docs/faults.md#the-soak): the flagship, 4 s of sim time a run, in
# every layout and in a rehearsal, with no fault or one drawn at random: an agent
# killed, an agent's process stopped (SIGSTOP) for seconds and resumed, the simulator
# killed. 100 runs: python3 run.py sweep choirbot_examples/sweeps/soak.yaml
# Judged: python3 run.py python scripts/soak.py --judge-sweep results/sweep-soak
# (every run without a fault ends where the idle single run ends, to the last bit; a
# faulted one names its fault, its robot stopped). scripts/soak.py also kills the
# runner itself and fills or write-protects the results' disk, which a sweep cannot.
name: soak
scenario: ../scenarios/hexagon.yaml

vary:
  options.layout: [single, per-agent, per-node]
  options:                              # each applied whole: one fault a run, or none
    - {}
    - {}
    - {rehearsal: true}
    - {kill_agent: 2, at: 1.5}
    - {kill_agent: 5, at: 0.7}
    - {stop_agent: 1, stop_for: 3, at: 1.0}
    - {stop_agent: 4, stop_for: 1, at: 2.2}
    - {kill_simulator: true, at: 2.0}

combine: random
samples: 100
seed: 1

options:
  duration: 4

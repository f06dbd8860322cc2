"""The soak: hundreds of runs of the shipped scenarios, in every layout, beside busy
loops, with faults drawn from a seed, each run judged (docs/faults.md#the-soak).

Modules: ``draw`` (the runs a seed makes, and the command line of each), ``execute``
(one run as a user's command: its disk, its bound, a killed runner, what it leaves
behind), ``judge`` (the verdict on what it did), ``cli`` (``scripts/soak.py``).
Nothing here imports rclpy: the runs are the command line's, in processes of their own.
"""

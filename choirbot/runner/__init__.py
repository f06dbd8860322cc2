"""What replaces ``ros2 launch``: the orchestrator that runs a scenario end to end (its
processes, DDS isolation, the monitor node) and writes the results folder."""

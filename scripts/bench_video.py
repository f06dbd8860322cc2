#!/usr/bin/env python3
"""What a large team's video costs to draw: a generated team of ``--robots`` going in
straight lines from its start to its target, drawn as its density (the default above
``choirbot.viz.video.DENSITY_OVER`` robots) and as a glyph and a path per robot (what
every team got before), in turns, ``--repeats`` times each, in one invocation.

Machines here are shared and noisy: the ratio of the medians is the comparable number.
Prints the wall seconds to draw every frame (encoding excluded: the same frames cost
the encoder the same) and the frames drawn.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from choirbot.core.recording import STATE_COLUMNS
from choirbot.core.run_data import RunData
from choirbot.core.scenario.presets import team_scenario
from choirbot.runner.laws import resolve_law
from choirbot.viz import video

CONFIGS = ("density", "glyphs")


def team_run(n: int, seconds: float, hz: float = 10.0) -> RunData:
    """``n`` robots from their start to their target in ``seconds``, sampled at ``hz``."""
    scenario = team_scenario(n)
    times = np.arange(int(seconds * hz) + 1) / hz
    start, end = scenario.initial_positions[:, :2], scenario.target[:, :2]
    share = np.clip(times / seconds, 0.0, 1.0)[:, None, None]
    states = np.zeros((len(times), n, len(STATE_COLUMNS)))
    states[..., :2] = start + share * (end - start)
    return RunData(times, states, scenario, resolve_law(scenario).convergence, 0.05)


def draw_all(run: RunData, config: str, max_frames: int) -> tuple[float, int]:
    """Wall seconds to make and draw every frame of ``run``'s video as ``config``."""
    over = video.DENSITY_OVER
    video.DENSITY_OVER = over if config == "density" else run.states.shape[1]
    try:
        start = time.perf_counter()
        frames = video.Frames(run, size_px=video.DEFAULT_SIZE_PX, fps=video.DEFAULT_FPS, max_frames=max_frames)
        for _ in frames:
            pass
        frames.close()
        return time.perf_counter() - start, len(frames)
    finally:
        video.DENSITY_OVER = over


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--robots", type=int, default=1000)
    p.add_argument("--seconds", type=float, default=6.0, help="sim seconds of the run (10 frames each)")
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args()
    run = team_run(args.robots, args.seconds)
    walls: dict[str, list[float]] = {c: [] for c in CONFIGS}
    for _ in range(args.repeats):
        for config in CONFIGS:
            wall, frames = draw_all(run, config, video.DEFAULT_MAX_FRAMES)
            walls[config].append(wall)
            print(f"{config:8s} {wall:6.2f} s for {frames} frames", flush=True)
    base = statistics.median(walls["glyphs"])
    for config in CONFIGS:
        median = statistics.median(walls[config])
        print(f"{config:8s} median {median:6.2f} s  ({median / base:.2f} of the glyphs')")


if __name__ == "__main__":
    main()

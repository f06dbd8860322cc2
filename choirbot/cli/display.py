"""``choirbot plot`` and ``choirbot view``: a run drawn, as PNGs of its results (or of a
bag), or live in pybullet's window."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import yaml

from choirbot.errors import ChoirbotError


def view(args: argparse.Namespace) -> int:
    """The window of ``--gui`` (:mod:`choirbot.viz.gui`), joined to a run already going."""
    from choirbot.viz.gui import main as window

    if not os.environ.get("DISPLAY"):
        raise ChoirbotError("the window needs a display, and DISPLAY is not set (a desktop, or xvfb-run -a ...)")
    robot = args.robot
    if robot is None and args.run is not None and (args.run / "scenario.yaml").exists():
        robot = yaml.safe_load((args.run / "scenario.yaml").read_text()).get("robot")
    return window(["--ros-args", "-p", f"robot:={robot or 'turtlebot3_burger'}"])


def plot(args: argparse.Namespace) -> int:
    from choirbot.runner.results import read_bag, read_run
    from choirbot.viz.plots import plot_comparison, plot_run

    def read(path: Path):
        return read_bag(path, args.scenario) if path.suffix == ".mcap" else read_run(path)

    if len(args.run) > 1:
        if args.out is None or args.out.suffix != ".png":
            raise ChoirbotError("comparing runs writes one PNG: give it with --out FILE.png")
        runs = {}
        for path in args.run:
            run = read(path)
            safety = "off" if run.scenario.safety is None else f"on, {run.scenario.safety.distance_m:g} m"
            runs[f"{path.name} (safety {safety})"] = run
        print(plot_comparison(runs, args.out))
        return 0
    (path,) = args.run
    out = args.out or (path.parent if path.suffix == ".mcap" else path)
    out.mkdir(parents=True, exist_ok=True)
    for written in plot_run(out, read(path)):
        print(written)
    return 0

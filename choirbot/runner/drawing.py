"""A run's pictures, drawn from its results folder by two processes at once, started
with the team.

Each is ``python -m choirbot.runner.drawing FOLDER --part K``: it loads what it needs
(matplotlib, the scenario and its law: 0.5 s) while the team starts up, then waits;
once the runner has written ``trajectories.csv`` and ``metrics.json`` it draws its part
(:func:`part_of`: every PNG; the video), the two about as long, each on a core.
Processes of their own, not multiprocessing's: its spawn re-imports the main script,
and a user's script that calls ``run`` without a main guard ran its run again.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
from functools import partial
from pathlib import Path

from choirbot.errors import ChoirbotError
from choirbot.runner.events import Events
from choirbot.runner.processes import die_with_parent
from choirbot.runner.results import ResultsError, read_run, run_scenario, writing

PARTS = 2
VIDEO = "video"
#: What the runner writes to a drawing process once the results are there to draw.
GO = "draw\n"
#: A drawing process's exit code when the results folder cannot take its pictures.
CANNOT_WRITE = 3


def part_of(name: str) -> int:
    """Which process draws a picture (a PNG by its file name, or ``video``): the video
    takes as long as every PNG."""
    return 1 if name == VIDEO else 0


class Drawing:
    """The drawing processes of a run whose results go to ``folder`` (its
    ``scenario.yaml`` written): started now, then told to draw (:meth:`draw`) or not
    (:meth:`cancel`)."""

    def __init__(self, folder: Path) -> None:
        parent, pipe = os.getpid(), subprocess.PIPE
        argv = [sys.executable, "-m", __name__, str(folder), "--part"]
        start = partial(subprocess.Popen, stdin=pipe, stdout=pipe, stderr=pipe, text=True,
                        preexec_fn=lambda: _drawing_child(parent))  # fmt: skip
        self.processes = [start([*argv, str(k)]) for k in range(PARTS)]

    def draw(self) -> None:
        """Draw, the results folder written.

        :raises ResultsError: when the folder cannot take them (a full disk).
        :raises ChoirbotError: naming what else failed (a video encoder, say)."""
        try:
            for process in self.processes:
                try:
                    process.stdin.write(GO)
                    process.stdin.flush()
                except BrokenPipeError:  # it ended early: what it said tells why
                    pass
            said = [process.communicate() for process in self.processes]
        finally:
            self.cancel()
        for process, (_, err) in zip(self.processes, said, strict=True):
            if process.returncode != 0:
                what = (err.strip().splitlines() or [f"exit code {process.returncode}"])[-1]
                if process.returncode == CANNOT_WRITE:
                    raise ResultsError(what.removeprefix("error: "))
                if what.startswith("error: "):
                    raise ChoirbotError(what.removeprefix("error: "))
                raise ChoirbotError(f"a drawing process failed: {what}")

    def cancel(self) -> None:
        """No drawing (or no more): every process gone (killed: it has written nothing)."""
        for process in self.processes:
            if process.poll() is None:
                process.kill()
            process.wait()
            for stream in (process.stdin, process.stdout, process.stderr):
                stream.close()


def draw_samples(drawing: Drawing, folder: Path, events: Events) -> str | None:
    """The PNGs and the video of a run, said first; what went wrong, if anything: a
    video encoder that fails must not cost the run its metrics."""
    events.note(f"drawing the plots and the video into {folder} ...")
    try:
        drawing.draw()
    except ResultsError:
        raise
    except ChoirbotError as exc:
        events.warning(f"warning: {exc}")
        return str(exc)
    return None


def _drawing_child(parent: int) -> None:
    """Before exec: Ctrl-C is the runner's to handle, not its; it goes if the runner dies."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent(parent)


def main(argv: list[str] | None = None) -> int:
    """A drawing process: load, wait for the runner's word, draw part ``--part`` of the
    results folder's pictures."""
    p = argparse.ArgumentParser(prog=f"python -m {__name__}", description=main.__doc__)
    p.add_argument("folder", type=Path, help="a run's results folder")
    p.add_argument("--part", type=int, choices=range(PARTS), required=True, help="which part of the pictures")
    args = p.parse_args(argv)
    from choirbot.viz.plots import SUMMARY, plot_pngs, png_figures
    from choirbot.viz.video import write_video

    try:
        run_of = run_scenario(args.folder)
        if sys.stdin.readline() != GO:
            return 0  # no drawing after all
        run = read_run(args.folder, run_of)
        pngs = [name for name in [*png_figures(run), SUMMARY] if part_of(name) == args.part]
        with writing(args.folder):
            plot_pngs(args.folder, run, pngs)
            if part_of(VIDEO) == args.part:
                write_video(args.folder, run)
    except ChoirbotError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return CANNOT_WRITE if isinstance(exc, ResultsError) else 1
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""``--gui``: pybullet's window on a virtual X server, looked at and closed as a user would."""

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import ImageGrab
from Xlib import display as xdisplay
from xvfb import virtual_display

from choirbot.runner.plan import FLAGSHIP

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def display():
    """A virtual X server of this test's own (Xvfb picks a free display number)."""
    xvfb = shutil.which("Xvfb")
    if xvfb is None:
        pytest.fail("Xvfb is not installed: `python3 run.py test` installs it as root, or: apt-get install xvfb")
    with virtual_display(xvfb) as screen:
        yield screen


def bullet_windows(screen: str):
    """The X connection and pybullet's windows on ``screen``, the newest last (stacking order)."""
    d = xdisplay.Display(screen)
    return d, [w for w in d.screen().root.query_tree().children if "Bullet" in str(w.get_wm_name() or "")]


def bullet_window(screen: str):
    """pybullet's (first) window on ``screen``, once it is mapped (None before)."""
    d, windows = bullet_windows(screen)
    if windows:
        return d, windows[0]
    d.close()
    return None


def team_pixels(screen: str) -> dict[str, int]:
    """How many pixels of a screenshot are edge red, edge green and robot-disc blue."""
    rgb = np.asarray(ImageGrab.grab(xdisplay=screen).convert("RGB")).astype(int)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    counts = {
        "red": int(np.sum((r > 150) & (g < 90) & (b < 90))),
        "green": int(np.sum((g > 140) & (r < 90) & (b < 100))),
        "disc": int(np.sum((b > 150) & (r < 80) & (g < 130))),
    }
    return counts


def test_without_a_display_the_window_is_refused_with_what_to_do(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    argv = [sys.executable, "-m", "choirbot.cli", "run", str(FLAGSHIP), "--gui", "--out", str(tmp_path)]
    result = subprocess.run(argv, capture_output=True, text=True, env=env, timeout=60)
    assert result.returncode == 2
    assert "--gui opens a window, but DISPLAY is not set" in result.stderr
    assert "xvfb-run" in result.stderr


@pytest.mark.slow
def test_a_window_that_cannot_open_ends_the_run_with_what_pybullet_said(tmp_path):
    """A display that is set but not there: the viewer dies before its window opens."""
    argv = [sys.executable, "-m", "choirbot.cli", "run", str(FLAGSHIP), "--gui", "--out", str(tmp_path / "run")]
    result = subprocess.run(argv, capture_output=True, text=True, env={**os.environ, "DISPLAY": ":9999"}, timeout=120)
    assert result.returncode == 1, result.stdout + result.stderr
    assert "error: the pybullet window did not open:" in result.stderr
    assert "cannot connect to X server" in result.stderr
    assert json.loads((tmp_path / "run" / "metrics.json").read_text())["complete"] is False


def join_and_leave(run: Path, screen: str, proc: subprocess.Popen) -> None:
    """``choirbot --run DIR view``: a second window on the same run, whose closing
    leaves the run going."""
    view = subprocess.Popen(
        [sys.executable, "-m", "choirbot.cli", "--run", str(run), "view"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env={**os.environ, "DISPLAY": screen},
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        while len(bullet_windows(screen)[1]) < 2 and view.poll() is None and time.monotonic() < deadline:
            time.sleep(0.2)
        d, windows = bullet_windows(screen)
        assert len(windows) == 2, "choirbot view opened no window"
        windows[-1].kill_client()
        d.sync()
        view.wait(timeout=30)
    finally:
        if view.poll() is None:
            view.kill()
    time.sleep(1.0)  # the run would see a window of its own gone within 0.2 s
    assert proc.poll() is None, "closing choirbot view's window ended the run"


@pytest.mark.slow
def test_the_window_shows_robots_and_edges_and_closing_it_ends_the_run(display, tmp_path):
    out = tmp_path / "run"
    log = open(tmp_path / "stdout.log", "w")
    proc = subprocess.Popen(
        [sys.executable, "-u", "-m", "choirbot.cli", "run", str(FLAGSHIP), "--gui", "--out", str(out),
         "--tol", "1e-6", "--duration", "300", "--no-plots"],  # the window is what is looked at
        stdout=log, stderr=subprocess.STDOUT, env={**os.environ, "DISPLAY": display},
    )  # fmt: skip
    try:
        deadline, counts = time.monotonic() + 120, {}
        while time.monotonic() < deadline and proc.poll() is None:
            found = bullet_window(display)
            if found is not None:
                found[0].close()
                counts = team_pixels(display)
                if counts["red"] + counts["green"] > 300 and counts["disc"] > 100:
                    break
            time.sleep(0.5)
        assert proc.poll() is None, (tmp_path / "stdout.log").read_text()
        assert counts.get("disc", 0) > 100, f"no robots in the window: {counts}"
        assert counts["red"] + counts["green"] > 300, f"no edges in the window: {counts}"
        join_and_leave(out, display, proc)
        # the close button: a window manager kills the client of a window that does not
        # ask to be closed (pybullet's does not)
        d, w = bullet_window(display)
        w.kill_client()
        d.sync()
        assert proc.wait(timeout=60) == 1
    finally:
        if proc.poll() is None:
            proc.kill()
        log.close()
    output = (tmp_path / "stdout.log").read_text()
    assert "interrupted (the pybullet window was closed): stopping every process" in output
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["end_reason"] == "interrupted (the pybullet window was closed)"
    assert metrics["samples"] > 0
    # real time by default with a window: the simulator never runs ahead of the wall clock
    assert metrics["performance"]["real_time_factor"] <= 1.05

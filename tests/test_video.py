"""A run's video (choirbot.viz.video): written, decoded back, and looked at."""

from __future__ import annotations

from pathlib import Path

import imageio_ffmpeg
import numpy as np
import pytest
from PIL import Image

from choirbot.core.run_data import RunData
from choirbot.core.scenario import load_scenario
from choirbot.errors import ChoirbotError
from choirbot.runner.laws import resolve_law
from choirbot.runner.plan import FLAGSHIP
from choirbot.viz.video import frame_samples, write_gif, write_video


def flagship_run(samples: int = 400, hz: float = 20.0, move_s: float = 15.0) -> RunData:
    """The flagship's team going in straight lines from its start to the hexagon's
    corners in ``move_s``, then standing still: every edge error ends at zero."""
    scenario = load_scenario(FLAGSHIP)
    law = resolve_law(scenario)
    times = 100.0 + np.arange(samples) / hz  # a run's clock need not start at 0
    start, end = scenario.initial_positions[:, :2], scenario.target[:, :2]
    share = np.clip((times - times[0]) / move_s, 0.0, 1.0)[:, None, None]
    states = np.zeros((samples, scenario.n, 5))
    states[..., :2] = start + share * (end - start)
    states[..., 2] = np.arctan2(*(end - start).T[::-1])
    return RunData(times, states, scenario, law.convergence, 0.05)


def mp4_frames(path: Path) -> tuple[dict, list[np.ndarray]]:
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    width, height = meta["size"]
    return meta, [np.frombuffer(f, np.uint8).reshape(height, width, 3) for f in reader]


def gif_frames(path: Path) -> tuple[Image.Image, list[np.ndarray]]:
    image = Image.open(path)
    frames = []
    for k in range(image.n_frames):
        image.seek(k)
        frames.append(np.asarray(image.convert("RGB")))
    return image, frames


def reds_and_greens(frame: np.ndarray) -> tuple[int, int]:
    """Pixels of the edges' colours: red (far off their lengths), green (on them)."""
    r, g, b = (frame[..., k].astype(int) for k in range(3))
    return int((r - np.maximum(g, b) > 90).sum()), int((g - np.maximum(r, b) > 60).sum())


def assert_edges_turn_green(first: np.ndarray, last: np.ndarray, area: float) -> None:
    """Red edges at the start, green ones at the end; ``area`` scales the counts with
    the frame's pixels (1 at 480 x 480)."""
    (red0, green0), (red1, green1) = reds_and_greens(first), reds_and_greens(last)
    assert red0 > 1000 * area and red1 < 200 * area, (red0, red1)
    assert green1 > 1500 * area and green1 > 4 * green0, (green0, green1)
    caption = slice(0, round(24 * np.sqrt(area)))
    assert not np.array_equal(first[caption], last[caption]), "the caption's time and metric should change"


def test_frames_are_spaced_in_sim_time_and_capped():
    times = np.arange(400) / 20.0
    indices, speed = frame_samples(times, fps=10, max_frames=200)
    assert len(indices) == 200 and indices[0] == 0 and indices[-1] == 399
    assert np.all(np.diff(indices) >= 1) and speed == pytest.approx(1.0, abs=0.01)
    indices, speed = frame_samples(np.arange(2400) / 20.0, fps=10, max_frames=200)
    assert len(indices) == 200 and speed == pytest.approx(6.0, rel=0.01)  # a 2 min run plays 6x
    assert frame_samples(np.array([3.0]), fps=10, max_frames=200) == (pytest.approx([0]), 1.0)
    with pytest.raises(ChoirbotError, match="no samples"):
        frame_samples(np.array([]), fps=10, max_frames=200)


def test_flagship_video_is_an_h264_mp4_whose_edges_turn_green(tmp_path):
    run = flagship_run()
    path = write_video(tmp_path, run)
    assert path == tmp_path / "animation.mp4" and not (tmp_path / "animation.mp4.partial").exists()
    meta, frames = mp4_frames(path)
    assert meta["codec"] == "h264" and meta["pix_fmt"].startswith("yuv420p") and meta["fps"] == 10
    assert len(frames) == 200 and frames[0].shape == (480, 480, 3)
    assert meta["duration"] == pytest.approx(20.0, abs=0.2)  # 20 s of sim time, played in real time
    assert not np.array_equal(frames[0], frames[-1])
    assert_edges_turn_green(frames[0], frames[-1], area=1.0)
    assert path.stat().st_size < 1_000_000


def test_gif_fallback_draws_the_same_frames(tmp_path):
    run = flagship_run()
    path = write_video(tmp_path, run, encoder="gif", max_frames=50, size_px=240)
    assert path == tmp_path / "animation.gif"
    image, frames = gif_frames(path)
    assert len(frames) == 50 and image.size == (240, 240)
    assert image.info["duration"] == 100 and image.info["loop"] == 0
    assert not np.array_equal(frames[0], frames[-1])
    assert_edges_turn_green(frames[0], frames[-1], area=0.25)


def test_readme_gif_is_small(tmp_path):
    path = write_gif(tmp_path / "flagship.gif", flagship_run())
    image, frames = gif_frames(path)
    assert len(frames) == 120 and image.size == (360, 360)
    assert path.stat().st_size < 1_500_000
    assert_edges_turn_green(frames[0], frames[-1], area=(360 / 480) ** 2)


@pytest.mark.parametrize("encoder", ["auto", "gif"])
def test_a_run_of_one_sample_is_a_one_frame_video(tmp_path, encoder):
    run = flagship_run(samples=1)
    path = write_video(tmp_path, run, encoder=encoder)
    frames = mp4_frames(path)[1] if path.suffix == ".mp4" else gif_frames(path)[1]
    assert len(frames) == 1 and frames[0].shape == (480, 480, 3)
    assert reds_and_greens(frames[0])[0] > 1000


def test_a_run_without_samples_is_refused(tmp_path):
    run = flagship_run()
    empty = RunData(run.times[:0], run.states[:0], run.scenario, run.convergence, run.tol)
    with pytest.raises(ChoirbotError, match="no samples"):
        write_video(tmp_path, empty)
    with pytest.raises(ChoirbotError, match="no samples"):
        write_gif(tmp_path / "x.gif", empty)
    with pytest.raises(ChoirbotError, match="encoder must be one of"):
        write_video(tmp_path, run, encoder="webm")
    assert list(tmp_path.iterdir()) == []


def test_a_law_without_a_metric_still_has_a_video(tmp_path):
    run = flagship_run(samples=40)
    bare = RunData(run.times, run.states, run.scenario, None, None)
    image, frames = gif_frames(write_video(tmp_path, bare, encoder="gif", size_px=160))
    assert len(frames) == 20 and image.size == (160, 160)


def test_a_task_is_drawn_hollow_while_open_and_in_its_robots_colour_once_served():
    from choirbot.core.task_metrics import TaskMark
    from choirbot.viz.video import ROBOT_COLOURS, Frames

    run = flagship_run(samples=200)
    mark = TaskMark(seq_num=0, position=(0.0, 0.0), issued_s=2.0, served_s=6.0, robot=1)
    run = RunData(run.times, run.states, run.scenario, run.convergence, run.tol, (mark,))
    frames = Frames(run, size_px=480, fps=10, max_frames=100)
    ax = frames.figure.axes[0]
    x, y = ax.transData.transform(mark.position)
    row, col = frames.size[1] - round(y), round(x)  # pixel rows count from the top

    def around(t: float) -> np.ndarray:
        frame = int(np.argmin(np.abs(run.times[frames.indices] - run.times[0] - t)))
        pixels = np.asarray(frames.draw(frame)).reshape(frames.size[1], frames.size[0], 4)
        return pixels[row - 8 : row + 9, col - 8 : col + 9, :3].astype(int)

    def outline(box: np.ndarray) -> int:
        return int((box.max(axis=2) < 80).sum())  # the diamond's black edge

    served = np.array([int(ROBOT_COLOURS[1][k : k + 2], 16) for k in (1, 3, 5)])
    before, opened, done = around(1.0), around(4.0), around(8.0)
    assert outline(before) == 0 and outline(opened) > 10  # issued at 2 s
    assert np.abs(opened[8, 8] - before[8, 8]).max() < 30  # hollow: the background shows through
    assert np.abs(done[8, 8] - served).max() < 40, done[8, 8]  # served at 6 s by robot 1


def test_a_flying_team_is_seen_from_the_side_under_the_top_view_at_its_heights():
    """The octahedron taking off: in the side view, under the top view on its x axis,
    each flyer's square is at its height."""
    from choirbot.core.recording import STATE_COLUMNS
    from choirbot.viz.video import ROBOT_COLOURS, Frames

    scenario = load_scenario(Path(FLAGSHIP).parent / "octahedron.yaml")
    times = np.arange(100) / 20.0
    states = np.zeros((100, 6, len(STATE_COLUMNS)))
    states[..., :2] = scenario.initial_positions[:, :2]
    states[..., 5] = np.minimum(times[:, None] * 0.5, scenario.takeoff_heights)  # climbing at 0.5 m/s
    frames = Frames(RunData(times, states, scenario, resolve_law(scenario).convergence, 0.05), size_px=480, fps=10,
                    max_frames=100)  # fmt: skip
    top, side = frames.figure.axes
    assert side.get_xlim() == top.get_xlim() and side.get_ylim()[1] > scenario.takeoff_heights.max()
    pixels = np.asarray(frames.draw(len(frames) - 1)).reshape(frames.size[1], frames.size[0], 4)[..., :3].astype(int)
    colour = np.array([int(ROBOT_COLOURS[0][k : k + 2], 16) for k in (1, 3, 5)])
    x, z = states[-1, 0, 0], states[-1, 0, 5]
    px, py = side.transData.transform((x, z))
    row, col = frames.size[1] - round(py), round(px)
    assert np.abs(pixels[row, col] - colour).max() < 40, pixels[row, col]  # flyer 0's square, at its height
    px, py = side.transData.transform((x, z + 0.3))
    assert np.abs(pixels[frames.size[1] - round(py), round(px)] - colour).max() > 60  # not above it


SCRIPT = """
from choirbot.runner import run

result = run({scenario!r}, out={out!r}, duration=1.0)
print("ran", result.complete)
"""


@pytest.mark.slow
def test_a_script_without_a_main_guard_runs_once_and_gets_every_picture(tmp_path):
    """The pictures are drawn by processes of their own: multiprocessing's spawn had
    re-imported the user's script, which ran its run a second time."""
    import subprocess
    import sys

    out = tmp_path / "run"
    (tmp_path / "script.py").write_text(SCRIPT.format(scenario=str(FLAGSHIP), out=str(out)))
    done = subprocess.run([sys.executable, "script.py"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0 and done.stdout.splitlines() == ["ran True"], done.stdout + done.stderr
    pictures = {"plot.png", "trajectories.png", "edge_errors.png", "min_distance.png", "commands.png", "animation.mp4"}
    assert pictures <= {p.name for p in out.iterdir()}
    summary = Image.open(out / "plot.png")
    assert summary.height == 550 and summary.width > 3 * 550  # three views side by side, each 5 in high


def test_a_large_team_is_drawn_as_its_density():
    """Two hundred robots on their grid, the first hundred on one spot for the first
    second: each robot's cell light blue, that spot's the darkest, and nothing drawn
    where nobody is (a triangle each, and each one's path, are a smear at this size)."""
    from choirbot.core.recording import STATE_COLUMNS
    from choirbot.core.scenario.presets import team_scenario
    from choirbot.viz.video import DENSITY_CELLS, Frames

    scenario = team_scenario(200)
    grid = scenario.target[:, :2]
    times = np.arange(20) / 10.0
    states = np.zeros((20, scenario.n, len(STATE_COLUMNS)))
    states[..., :2] = grid
    states[:10, :100, :2] = grid[0]
    frames = Frames(RunData(times, states, scenario, resolve_law(scenario).convergence, 0.05), size_px=480, fps=10,
                    max_frames=100)  # fmt: skip
    assert frames.density is not None and frames.density.norm.vmax == 100
    assert Frames(flagship_run(samples=2), size_px=480, fps=10, max_frames=100).density is None  # six: triangles

    def colour(pixels: np.ndarray, xy: np.ndarray) -> np.ndarray:
        px, py = frames.figure.axes[0].transData.transform(xy)
        return pixels[frames.size[1] - round(py), round(px)]

    cell = (frames.extent[1] - frames.extent[0]) / DENSITY_CELLS
    first, last = (np.asarray(frames.draw(k)).reshape(frames.size[1], frames.size[0], 4)[..., :3].astype(int)
                   for k in (0, len(frames) - 1))  # fmt: skip
    spot, lone, nobody = colour(first, grid[0]), colour(last, grid[0]), colour(last, grid[0] - [0, 2 * cell + 2])
    assert spot[2] > spot[0] + 80 and spot.sum() < 200  # a dark blue
    assert lone[2] > lone[0] + 40 and lone.sum() > spot.sum() + 150  # a light one
    assert nobody.min() > 200  # the white (or the axes' light grid)

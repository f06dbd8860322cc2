"""The video of a run, drawn from its trajectories: ``animation.mp4`` in its results
folder (``animation.gif`` where no MP4 encoder is found), and small GIFs for docs.

Every frame draws a :class:`choirbot.core.view.TeamView`: the robots as triangles
pointing where they head (leaders outlined in black), their paths so far, the graph's
edges coloured by their error, the target (dashed, crosses), and the sim time with the
law's metric; seen from above, and for a flying team also from the side, under it
(:mod:`choirbot.viz.side_view`). Every run writes one, so a frame must be cheap: the axes are drawn once
and only the moving artists are redrawn onto that background (blitting), and frames go
straight from matplotlib's buffer to the encoder. The MP4 encoder is the ffmpeg that
``imageio-ffmpeg`` bundles (pip-installable), else an ``ffmpeg`` on PATH; without
either, Pillow writes a GIF.
"""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Literal, get_args

import numpy as np
from matplotlib import colormaps, font_manager
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.colors import ListedColormap, to_rgb
from matplotlib.figure import Figure
from matplotlib.image import AxesImage
from PIL import Image, ImageDraw, ImageFont

from choirbot.core.graphs import edge_path
from choirbot.core.view import RED_AT_TOLERANCES, TeamView, error_colours, team_view
from choirbot.errors import ChoirbotError
from choirbot.viz.side_view import SideView, side_top

if TYPE_CHECKING:
    from choirbot.core.run_data import RunData

#: Frames drawn per second of sim time, and the video's frame rate: real time, unless
#: that would take more than ``max_frames`` frames (then a longer run plays faster).
DEFAULT_FPS = 10
#: Caps what a long run costs to draw and to store.
DEFAULT_MAX_FRAMES = 200
#: The video's width and height (px; even, as H.264's yuv420p needs).
DEFAULT_SIZE_PX = 480
#: A README GIF: smaller and shorter, to stay well under ~1.5 MB.
GIF_SIZE_PX, GIF_MAX_FRAMES = 360, 120
#: The figure is always this many inches square, its dpi set by the size in pixels, so
#: that text and markers keep their proportions at any size.
FIGURE_IN = 6.0
#: Robot colours: no reds or greens, which are the edges' errors.
ROBOT_COLOURS = ["#1f77b4", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#17becf", "#bcbd22"]
#: A speed-up this close to 1 is shown as real time.
REAL_TIME_WITHIN = 0.05
#: A robot's marker, pointing along +x, in units of its size.
TRIANGLE = np.array([[1.0, 0.0], [-0.6, 0.55], [-0.6, -0.55]])
#: The target's crosses (r, g, b, a).
CROSS = (0.35, 0.35, 0.35, 1.0)
#: The caption's font size (pt).
CAPTION_PT = 9
#: A team larger than this is drawn as its density: robots per cell of a square grid of
#: :data:`DENSITY_CELLS` a side, over its edges drawn thin, with no paths and no target
#: (a thousand triangles, paths and crosses are a smear, and cost each frame what the
#: team's size does; the edges' colours say how far from the target it is).
DENSITY_OVER, DENSITY_CELLS = 100, 96
#: The edges' width (px): a small team's, and a dense one's.
EDGE_PX, DENSE_EDGE_PX = 1.8, 0.6

Encoder = Literal["auto", "ffmpeg", "gif"]


def frame_samples(times: np.ndarray, fps: int, max_frames: int) -> tuple[np.ndarray, float]:
    """The samples the frames show, evenly spaced in sim time at ``fps`` frames per sim
    second but at most ``max_frames`` (nor more than there are samples), and how much
    faster than real time the video plays at ``fps``."""
    if len(times) == 0:
        raise ChoirbotError("the run has no samples: there is nothing to draw")
    if fps < 1 or max_frames < 1:
        raise ChoirbotError(f"fps and max_frames must be at least 1, got fps={fps}, max_frames={max_frames}")
    t = np.asarray(times, dtype=float) - times[0]
    duration = float(t[-1])
    n = int(min(max_frames, len(t), np.floor(duration * fps + 1e-9) + 1))
    if n <= 1:
        return np.array([len(t) - 1]), 1.0
    at = np.linspace(0.0, duration, n)
    indices = np.clip(np.searchsorted(t, at + 1e-9, side="right") - 1, 0, len(t) - 1)
    return indices, duration * fps / (n - 1)


class Frames:
    """The frames of one run, as RGBA buffers (H, W, 4) that the next frame overwrites.

    Building it draws the figure once without the moving artists and keeps that as the
    background. The paths only grow, so each frame adds its new stretch of them to that
    background; then it draws the target, the edges and the robots over it. A frame so
    costs a few milliseconds, whatever the run's length, instead of a full redraw. The
    caption, whose digits change every frame, is set by Pillow: matplotlib's text layout
    alone would cost more than the rest of the frame.
    """

    def __init__(self, run: RunData, *, size_px: int, fps: int, max_frames: int) -> None:
        self.run = run
        self.indices, self.speed = frame_samples(run.times, fps, max_frames)
        self.views = [team_view(run.times[k], run.states[k], run.scenario, run.convergence, run.tol, run.times[0])
                      for k in self.indices]  # fmt: skip
        goal = run.convergence is not None and run.convergence.goal is not None
        self.targets = [_target_path(v, run.scenario.adjacency, as_path=goal) for v in self.views]
        dpi = _even(size_px) / FIGURE_IN
        self.figure = Figure(figsize=(FIGURE_IN, FIGURE_IN), dpi=dpi)
        self.canvas = FigureCanvasAgg(self.figure)
        self._artists()
        self.canvas.draw()
        self.axes_only = self.canvas.copy_from_bbox(self.figure.bbox)
        self.trails, self.trails_to = self.axes_only, 0  # the background, with the paths up to that sample
        self.caption = _Caption(self.size[0], round(CAPTION_PT * dpi / 72))

    def __len__(self) -> int:
        return len(self.indices)

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) in pixels."""
        return self.canvas.get_width_height()

    def _artists(self) -> None:
        run, scenario = self.run, self.run.scenario
        flies = scenario.model.dims == 3  # the top view over a side view, on the same x axis
        ax = self.figure.add_axes((0.22, 0.33, 0.6, 0.6) if flies else (0.1, 0.05, 0.86, 0.86))
        ax.tick_params(labelsize=7, length=2, pad=2)
        ax.grid(True, lw=0.4, color="0.9")
        ax.set_axisbelow(True)
        (x0, x1), (y0, y1), width = _frame(run, self.targets)
        ax.set(xlim=(x0, x1), ylim=(y0, y1), aspect="equal")
        n = run.states.shape[1]
        self.extent = (x0, x1, y0, y1)
        self.density = self._density_artist(ax) if n > DENSITY_OVER else None
        leaders = set(scenario.leaders)
        colours = [ROBOT_COLOURS[i % len(ROBOT_COLOURS)] for i in range(n)]
        self.marker = max(scenario.model.footprint_radius, 0.022 * width) * np.array(
            [1.3 if i in leaders else 1.0 for i in range(n)]
        )
        # opaque (lightened) paths: their stretches join without darker dots
        paths = [tuple(0.65 * np.array(to_rgb(c)) + 0.35) for c in colours]
        self.paths = LineCollection([], colors=paths, linewidths=0.8)
        # one draw each: the dashed target; the edges and the target's crosses; the robots
        self.target_lines = LineCollection([], colors="0.35", linewidths=0.8, linestyles=(0, (6, 4)))
        self.lines = LineCollection([])
        self.robots = PolyCollection([], facecolors=colours,
                                     edgecolors=["k" if i in leaders else "w" for i in range(n)],
                                     linewidths=[1.8 if i in leaders else 0.6 for i in range(n)])  # fmt: skip
        self.cross = 0.012 * width * np.array([[[-1, -1], [1, 1]], [[-1, 1], [1, -1]]])
        # a task assignment's tasks: open ones hollow, served ones in the colour of the robot that served them
        self.tasks = ax.scatter(np.empty(0), np.empty(0), marker="D", s=30, linewidths=0.7, zorder=2)
        self.task_colours = colours
        dense = self.density is not None  # the image is in the axes already
        self.animated = [self.tasks, self.lines, self.density] if dense else [self.target_lines, self.tasks,
                                                                             self.lines, self.robots]  # fmt: skip
        for artist in [self.paths, *self.animated]:
            artist.set_animated(True)
            if artist is not self.density:
                ax.add_collection(artist)
        self.side = None
        if flies:
            side = self.figure.add_axes((0.22, 0.06, 0.6, 0.22), sharex=ax)
            side.tick_params(labelsize=7, length=2, pad=2)
            side.grid(True, lw=0.4, color="0.9")
            top = side_top(run.states, [v.target_points_3d[:, 2] for v in self.views])
            self.side = SideView(side, top, paths, colours, self.marker, self.cross)
        if self.views[0].edge_errors is None:  # no desired lengths: grey edges
            legend = "grey: the graph's edges"
        else:  # the scale error_colours uses
            legend = f"edges: green under {run.tol or 0.05:g} m, red at {RED_AT_TOLERANCES:g}× that"
        if any(len(target) for target in self.targets) and self.density is None:
            legend += " · --x target"
        if leaders:
            legend += " · black outline: leader"
        if run.tasks:
            legend += " · ◇ open task, ◆ served (by the robot of its colour)"
        if self.density is not None:
            legend += f" · robots per cell, darker: more (up to {self.density.norm.vmax:g})"
        self.figure.text(0.02, 0.935, legend, fontsize=6.5, color="0.35", va="center")

    def draw(self, frame: int) -> memoryview:
        """Frame ``frame``'s pixels (RGBA rows), valid until the next frame is drawn.
        Frames in order cost least; an earlier one redraws the paths from the start."""
        view, k = self.views[frame], self.indices[frame]
        if k < self.trails_to:
            self.trails, self.trails_to = self.axes_only, 0
        self.canvas.restore_region(self.trails)
        if self.density is not None:
            self.density.set_data(self._counts(view.positions, masked=True))
        elif k > self.trails_to:
            self.paths.set_segments(list(self.run.states[self.trails_to : k + 1, :, :2].transpose(1, 0, 2)))
            self.figure.draw_artist(self.paths)
            if self.side is not None:
                self.side.draw_trails(self.figure, self.run.states[self.trails_to : k + 1])
            self.trails, self.trails_to = self.canvas.copy_from_bbox(self.figure.bbox), k
        edges = [view.positions[[i, j]] for i, j in view.edges]
        if self.density is None:
            self.target_lines.set_segments(_pieces(self.targets[frame]))
            crosses = list((view.target_points[:, None, None, :] + self.cross).reshape(-1, 2, 2))
            self.robots.set_verts(self._triangles(view))
        else:
            crosses = []
        self.lines.set_segments(edges + crosses)
        self.lines.set_color(view.edge_colours() + [CROSS] * len(crosses))
        self.lines.set_linewidth([EDGE_PX if self.density is None else DENSE_EDGE_PX] * len(edges)
                                 + [1.0] * len(crosses))  # fmt: skip
        if self.run.tasks:
            self._show_tasks(view.elapsed)
        for artist in self.animated:
            self.figure.draw_artist(artist)
        if self.side is not None:
            self.side.draw(self.figure, view, view.edge_colours(), CROSS)
        pixels = self.canvas.buffer_rgba()
        self.caption.draw(np.asarray(pixels), self._caption(view))
        return pixels

    def __iter__(self) -> Iterator[memoryview]:
        return (self.draw(f) for f in range(len(self)))

    def _show_tasks(self, t: float) -> None:
        """The tasks issued by ``t`` (s into the run): open hollow, served filled."""
        shown = [m for m in self.run.tasks if m.issued_s <= t]
        served = [m.served_s is not None and m.served_s <= t for m in shown]
        self.tasks.set_offsets(np.array([m.position for m in shown]).reshape(-1, 2))
        self.tasks.set_facecolors([self.task_colours[m.robot] if done else "none"
                                   for m, done in zip(shown, served, strict=True)])  # fmt: skip
        self.tasks.set_edgecolors(["k"] * len(shown))

    def _density_artist(self, ax) -> AxesImage:
        """The team's density: a cell with one robot light, the most any cell holds in
        any frame darkest; empty cells blank."""
        most = max(int(self._counts(v.positions).max()) for v in self.views)
        cmap = ListedColormap(colormaps["Blues"](np.linspace(0.45, 1.0, 256))).with_extremes(bad=(0, 0, 0, 0))
        return ax.imshow(self._counts(self.views[0].positions, masked=True), extent=self.extent, origin="lower",
                         interpolation="nearest", cmap=cmap, vmin=1, vmax=max(most, 2))  # fmt: skip

    def _counts(self, positions: np.ndarray, *, masked: bool = False) -> np.ndarray:
        """Robots per cell (rows: y), with ``masked`` the empty cells masked."""
        x0, x1, y0, y1 = self.extent
        counts, _, _ = np.histogram2d(positions[:, 0], positions[:, 1], bins=DENSITY_CELLS,
                                      range=((x0, x1), (y0, y1)))  # fmt: skip
        return np.ma.masked_equal(counts.T, 0) if masked else counts.T

    def _triangles(self, view: TeamView) -> np.ndarray:
        """Each robot as a triangle pointing along its yaw, leaders a size larger."""
        c, s = np.cos(view.yaws), np.sin(view.yaws)
        rot = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)  # (N, 2, 2)
        return view.positions[:, None, :] + self.marker[:, None, None] * np.einsum("nij,kj->nki", rot, TRIANGLE)

    def _caption(self, view: TeamView) -> str:
        text = view.caption()
        if abs(self.speed - 1.0) > REAL_TIME_WITHIN:
            text += f"   {self.speed:.1f}× speed"
        return text

    def close(self) -> None:
        self.figure.clear()


class _Caption:
    """A line of text along the top of a frame, rendered by Pillow in matplotlib's
    monospace font (a tenth of the cost of a matplotlib text artist)."""

    def __init__(self, width: int, font_px: int) -> None:
        path = font_manager.findfont(font_manager.FontProperties(family="monospace"))
        try:
            self.font = ImageFont.truetype(path, font_px)
        except OSError:  # a Pillow without FreeType
            self.font = ImageFont.load_default()
        self.top, self.left = max(2, font_px // 3), max(4, width // 50)
        self.strip = Image.new("RGB", (width - 2 * self.left, round(1.6 * font_px)), "white")
        self.pen = ImageDraw.Draw(self.strip)

    def draw(self, pixels: np.ndarray, text: str) -> None:
        """Write ``text`` into ``pixels`` (H, W, 4), over what was there."""
        w, h = self.strip.size
        self.pen.rectangle((0, 0, w, h), fill="white")
        self.pen.text((0, 0), text, fill="black", font=self.font)
        pixels[self.top : self.top + h, self.left : self.left + w, :3] = np.asarray(self.strip)


def _even(n: int) -> int:
    """``n`` rounded down to an even number (at least 16): what yuv420p can hold."""
    return max(16, int(n) // 2 * 2)


def _pieces(path: np.ndarray) -> list[np.ndarray]:
    """A polyline's unbroken pieces (a NaN row breaks it), for a line collection."""
    breaks = np.flatnonzero(~np.isfinite(path).all(axis=1))
    pieces = [piece[np.isfinite(piece).all(axis=1)] for piece in np.split(path, breaks)]
    return [piece for piece in pieces if len(piece) >= 2]


def _target_path(view: TeamView, adjacency: np.ndarray, *, as_path: bool) -> np.ndarray:
    """The target as one polyline (NaN rows break it): the law's goal as it gives it,
    or the aligned target's points joined along the graph's edges."""
    if view.target is None:
        return np.empty((0, 2))
    if as_path:
        return view.target
    return edge_path(view.target, adjacency).reshape(-1, 2)


def _frame(run: RunData, targets: list[np.ndarray]) -> tuple[tuple[float, float], tuple[float, float], float]:
    """Square axes limits that hold every sample and every target drawn, with a margin."""
    tasks = np.array([m.position for m in run.tasks]).reshape(-1, 2)
    points = np.concatenate([run.states[:, :, :2].reshape(-1, 2), tasks, *targets])
    points = points[np.isfinite(points).all(axis=1)]
    if len(points) == 0:
        points = np.zeros((1, 2))
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre = (lo + hi) / 2
    half = max(float((hi - lo).max()) / 2, 0.5) * 1.08 + 2 * run.scenario.model.footprint_radius
    return (centre[0] - half, centre[0] + half), (centre[1] - half, centre[1] + half), 2 * half


def ffmpeg_exe() -> str | None:
    """The ffmpeg to encode MP4 with: imageio-ffmpeg's own binary (pip installs it, so a
    plain install has one), else one on PATH; None when there is neither."""
    try:
        import imageio_ffmpeg

        return imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError):
        return shutil.which("ffmpeg")


def write_video(folder: Path, run: RunData, *, max_frames: int = DEFAULT_MAX_FRAMES, fps: int = DEFAULT_FPS,
                size_px: int = DEFAULT_SIZE_PX, encoder: Encoder = "auto") -> Path:  # fmt: skip
    """Write the run's video into its results folder: ``animation.mp4`` (H.264, yuv420p,
    which browsers and GitHub play) with ``encoder="auto"`` when an ffmpeg is found, else
    ``animation.gif``; ``"ffmpeg"`` insists on the MP4, ``"gif"`` asks for the GIF.

    :returns: the path written.
    :raises ChoirbotError: the run has no samples, or ffmpeg is wanted but missing or fails.
    """
    if encoder not in get_args(Encoder):
        raise ChoirbotError(f"encoder must be one of {get_args(Encoder)}, got {encoder!r}")
    exe = None if encoder == "gif" else ffmpeg_exe()
    if encoder == "ffmpeg" and exe is None:
        raise ChoirbotError("no ffmpeg to write animation.mp4 with: pip install imageio-ffmpeg, or put one on PATH")
    frames = Frames(run, size_px=size_px, fps=fps, max_frames=max_frames)
    try:
        if exe is None:
            return _encode_gif(frames, Path(folder) / "animation.gif", fps)
        return _encode_mp4(frames, Path(folder) / "animation.mp4", fps, exe)
    finally:
        frames.close()


def write_gif(path: Path, run: RunData, *, size_px: int = GIF_SIZE_PX, max_frames: int = GIF_MAX_FRAMES,
              fps: int = DEFAULT_FPS) -> Path:  # fmt: skip
    """Write the run's video as a small looping GIF at ``path`` (e.g. for a README).

    :returns: ``path``.
    :raises ChoirbotError: the run has no samples.
    """
    frames = Frames(run, size_px=size_px, fps=fps, max_frames=max_frames)
    try:
        return _encode_gif(frames, Path(path), fps)
    finally:
        frames.close()


def _encode_mp4(frames: Frames, path: Path, fps: int, exe: str) -> Path:
    """Pipe the raw frames into ffmpeg (it encodes on the other core while the next frame
    is drawn); written under a temporary name, so a failed encode leaves no broken file."""
    width, height = frames.size
    partial = path.with_name(path.name + ".partial")
    command = [exe, "-hide_banner", "-loglevel", "error", "-y",
               "-f", "rawvideo", "-pix_fmt", "rgba", "-s", f"{width}x{height}", "-r", str(fps), "-i", "-",
               "-an", "-c:v", "libx264", "-preset", "veryfast", "-crf", "25", "-threads", "1",
               "-pix_fmt", "yuv420p", "-movflags", "+faststart", "-f", "mp4", str(partial)]  # fmt: skip
    try:
        process = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    except OSError as exc:  # an ffmpeg that cannot run here
        raise ChoirbotError(f"{exe} could not start to write {path}: {exc}") from None
    try:
        for pixels in frames:
            process.stdin.write(pixels)
    except BrokenPipeError:
        pass  # ffmpeg stopped: its error is read below
    except BaseException:  # drawing failed (or was interrupted): no half a video
        process.kill()
        process.communicate()
        partial.unlink(missing_ok=True)
        raise
    _, err = process.communicate()
    if process.returncode != 0:
        partial.unlink(missing_ok=True)
        raise ChoirbotError(f"{exe} could not write {path}: {err.decode(errors='replace').strip()[-800:]}")
    partial.replace(path)
    return path


def _encode_gif(frames: Frames, path: Path, fps: int) -> Path:
    """Write a GIF with Pillow, every frame mapped onto one palette (taken from the first
    and last frames and every edge colour) without dithering: flat colours stay flat,
    and Pillow stores only what changed from frame to frame."""
    width, height = frames.size

    def rgb(frame: int) -> Image.Image:
        return Image.frombuffer("RGBA", (width, height), frames.draw(frame), "raw", "RGBA", 0, 1).convert("RGB")

    ramp = error_colours(np.linspace(0, RED_AT_TOLERANCES, width), 1.0)
    sample = Image.new("RGB", (width, 2 * height + 1))
    sample.paste(rgb(0), (0, 0))
    sample.paste(rgb(len(frames) - 1), (0, height))
    sample.paste(Image.fromarray(np.uint8(255 * np.array([ramp]))), (0, 2 * height))
    palette = sample.quantize(colors=128, method=Image.Quantize.MEDIANCUT)
    images = [rgb(f).quantize(palette=palette, dither=Image.Dither.NONE) for f in range(len(frames))]
    partial = path.with_name(path.name + ".partial")
    images[0].save(partial, format="GIF", save_all=True, append_images=images[1:], duration=round(1000 / fps),
                   loop=0, optimize=False)  # fmt: skip
    partial.replace(path)
    return path

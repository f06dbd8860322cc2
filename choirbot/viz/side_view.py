"""A flying team's side view in the video (:mod:`choirbot.viz.video`): x against
height, under the top view and on its x axis: each flyer's path so far, the graph's
edges in their colours, the target's points, and the flyers as squares."""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.figure import Figure

from choirbot.core.recording import STATE_COLUMNS
from choirbot.core.view import TeamView

#: A flyer's marker seen from the side, in units of its size.
SQUARE = np.array([[-0.6, -0.6], [0.6, -0.6], [0.6, 0.6], [-0.6, 0.6]])
X, Z = STATE_COLUMNS.index("x"), STATE_COLUMNS.index("z")


class SideView:
    """The side view's artists on ``ax`` (x limits set by the caller); ``path_colours``
    and ``robot_colours`` by robot, ``marker`` each robot's size (m), ``cross`` the
    target's cross (2, 2, 2) in m."""

    def __init__(self, ax: Axes, top: float, path_colours: list, robot_colours: list, marker: np.ndarray,
                 cross: np.ndarray) -> None:  # fmt: skip
        ax.set_ylim(0.0, top)
        ax.set_ylabel("z (m)", fontsize=7, labelpad=2)
        self.marker, self.cross = marker, cross
        self.paths = LineCollection([], colors=path_colours, linewidths=0.8)
        self.lines = LineCollection([])
        self.robots = PolyCollection([], facecolors=robot_colours, edgecolors="w", linewidths=0.6)
        self.animated = [self.lines, self.robots]
        for artist in [self.paths, *self.animated]:
            artist.set_animated(True)
            ax.add_collection(artist)

    def draw_trails(self, figure: Figure, states: np.ndarray) -> None:
        """The paths over ``states`` (T, N, columns) onto the background being drawn."""
        self.paths.set_segments(list(states[:, :, [X, Z]].transpose(1, 0, 2)))
        figure.draw_artist(self.paths)

    def draw(self, figure: Figure, view: TeamView, edge_colours: list, cross_colour: tuple) -> None:
        """The edges, the target's points and the flyers of ``view``."""
        side = view.positions_3d[:, [0, 2]]
        edges = [side[[i, j]] for i, j in view.edges]
        crosses = list((view.target_points_3d[:, None, None, [0, 2]] + self.cross).reshape(-1, 2, 2))
        self.lines.set_segments(edges + crosses)
        self.lines.set_color(edge_colours + [cross_colour] * len(crosses))
        self.lines.set_linewidth([1.2] * len(edges) + [1.0] * len(crosses))
        self.robots.set_verts(side[:, None, :] + self.marker[:, None, None] * SQUARE)
        for artist in self.animated:
            figure.draw_artist(artist)


def side_top(states: np.ndarray, target_heights: list[np.ndarray]) -> float:
    """The side view's upper limit (m): above every sample and every target point."""
    heights = [states[:, :, Z].ravel(), *target_heights]
    return float(max(np.nanmax(np.concatenate(heights)), 0.5)) * 1.15 + 0.1

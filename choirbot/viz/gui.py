"""The pybullet window (``choirbot run --gui``): a node that draws ``/team/markers`` in
pybullet's OpenGL GUI, as RViz would draw them: the robots, the graph's edges coloured
by their error, the target, and a caption with time and the law's metric.

It is a process of its own (``python -m choirbot.viz.gui``), so that closing its window
ends only it: pybullet's window does not ask to close, a window manager kills its X
client, and the runner takes the viewer's end as a request to stop the run. Escape
closes it too. It needs a display: a desktop, or a virtual X server (Xvfb).
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field

import pybullet as pb
import pybullet_data
from visualization_msgs.msg import MarkerArray

from choirbot.core.robots import RobotModel
from choirbot.core.unicycle import yaw_from_quaternion
from choirbot.ros.figures import FAILED, READY, hand_over
from choirbot.ros.node import LeanNode
from choirbot.ros.params import declare, declare_robot
from choirbot.viz.markers import CAPTION, EDGES, MARKERS_TOPIC, ROBOTS, TARGET, Z

WINDOW_PX = (960, 720)
FRAME_HZ = 20.0  # how often the window takes the latest markers, and at most redraws
#: What the viewer prints once its window is open (pybullet ends the process when it
#: cannot reach the X server); it also hands over that it is ready (:mod:`choirbot.ros.figures`).
WINDOW_OPEN = "viewer: window open"
DISC_COLOUR = (0.15, 0.35, 0.85, 0.8)  # under each robot: a TurtleBot3 is small seen from metres away
TARGET_COLOUR = (0.1, 0.1, 0.1, 0.5)
FLYING_VIEW_M = 2.0  # the height a flying team's view holds (m)


@dataclass
class Scene:
    """What a MarkerArray holds, as the window draws it."""

    robots: list[tuple[float, float, float, float]] = field(default_factory=list)  # x, y, z, yaw by robot id
    segments: list[tuple[tuple, tuple, tuple]] = field(default_factory=list)  # (from, to: x, y, z; rgb)
    targets: list[tuple[float, float, float]] = field(default_factory=list)
    caption: str = ""


def scene_of(msg: MarkerArray) -> Scene:
    """The scene of :func:`choirbot.viz.markers.team_markers`' markers, read by namespace."""
    scene, robots = Scene(), {}
    for m in msg.markers:
        if m.ns == ROBOTS:
            q = m.pose.orientation
            p = m.pose.position
            robots[m.id] = (p.x, p.y, p.z, yaw_from_quaternion(q.x, q.y, q.z, q.w))
        elif m.ns == EDGES:
            for k in range(0, len(m.points) - 1, 2):
                a, b, c = m.points[k], m.points[k + 1], m.colors[k]
                scene.segments.append(((a.x, a.y, a.z), (b.x, b.y, b.z), (c.r, c.g, c.b)))
        elif m.ns == TARGET:
            scene.targets = [(p.x, p.y, p.z) for p in m.points]
        elif m.ns == CAPTION:
            scene.caption = m.text
    scene.robots = [robots[i] for i in sorted(robots)]
    return scene


class TeamWindow:
    """pybullet's GUI showing a team (no ROS): bodies for the robots and the target's
    points, debug lines for the edges, debug text for the caption. The camera frames the
    first scene, looking down at the team."""

    def __init__(self, model: RobotModel) -> None:
        # pybullet's window otherwise redraws as fast as it can: with software OpenGL
        # (Mesa's llvmpipe, as under Xvfb) that took 1.5 cores here; one llvmpipe thread
        # at 20 frames a second, 0.7 (its physics thread spins regardless)
        os.environ.setdefault("LP_NUM_THREADS", "1")
        size = f"--width={WINDOW_PX[0]} --height={WINDOW_PX[1]}"
        # without an X server, pybullet ends the process ("cannot connect to X server")
        self.client = pb.connect(pb.GUI, options=f"{size} --minGraphicsUpdateTimeMs={1000 / FRAME_HZ:.0f}")
        self.model = model
        pb.configureDebugVisualizer(pb.COV_ENABLE_GUI, 0, physicsClientId=self.client)  # no side panels
        pb.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=self.client)
        pb.loadURDF("plane.urdf", physicsClientId=self.client)
        self.robots: list[list[int]] = []  # the bodies of each robot
        self.targets: list[int] = []
        self.lines: list[int] = []
        self.caption = -1
        self.framed = False

    def is_open(self) -> bool:
        return bool(pb.isConnected(self.client))

    def draw(self, scene: Scene) -> None:
        c = self.client
        # every call waits for the window to render a frame unless rendering is off meanwhile
        pb.configureDebugVisualizer(pb.COV_ENABLE_RENDERING, 0, physicsClientId=c)
        if not self.framed:
            self._frame(scene)
        for k, (x, y, z, yaw) in enumerate(scene.robots):
            if k == len(self.robots):
                self.robots.append(self._robot_bodies())
            z = z if self.model.dims == 3 else 0.0  # a ground robot's markers float clear of the floor; it does not
            for body in self.robots[k]:
                pb.resetBasePositionAndOrientation(
                    body, (x, y, z), pb.getQuaternionFromEuler((0, 0, yaw)), physicsClientId=c
                )
        for k, point in enumerate(scene.targets):
            if k == len(self.targets):
                self.targets.append(self._body(pb.GEOM_SPHERE, TARGET_COLOUR, radius=0.1))
            pb.resetBasePositionAndOrientation(self.targets[k], point, (0, 0, 0, 1), physicsClientId=c)
        for body in self.targets[len(scene.targets) :]:  # fewer points than before: out of sight
            pb.resetBasePositionAndOrientation(body, (0, 0, -10), (0, 0, 0, 1), physicsClientId=c)
        for k, (a, b, rgb) in enumerate(scene.segments):
            replace = self.lines[k] if k < len(self.lines) else -1
            line = pb.addUserDebugLine(a, b, rgb, lineWidth=3, replaceItemUniqueId=replace, physicsClientId=c)
            if replace < 0:
                self.lines.append(line)
        while len(self.lines) > len(scene.segments):
            pb.removeUserDebugItem(self.lines.pop(), physicsClientId=c)
        self.caption = pb.addUserDebugText(scene.caption, self.caption_at, (0, 0, 0), textSize=1.6,
                                           replaceItemUniqueId=self.caption, physicsClientId=c)  # fmt: skip
        pb.configureDebugVisualizer(pb.COV_ENABLE_RENDERING, 1, physicsClientId=c)

    def _frame(self, scene: Scene) -> None:
        points = [(x, y, z) for x, y, z, _ in scene.robots] + scene.targets
        xs, ys = [p[0] for p in points], [p[1] for p in points]
        # a flying team is framed on the floor, before its takeoff: frame the air above it too
        height = max(FLYING_VIEW_M, *(p[2] for p in points)) if self.model.dims == 3 else 0.0
        centre = ((min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2, height / 2)
        extent = max(max(xs) - min(xs), max(ys) - min(ys), height, 1.0) + 1.0
        pitch = -30 if self.model.dims == 3 else -65  # a team in space seen from the side enough to show its heights
        pb.resetDebugVisualizerCamera(0.75 * extent, 0, pitch, centre, physicsClientId=self.client)
        self.caption_at = (min(xs) - 0.5, max(ys) + 0.8, height + Z)
        self.framed = True

    def _robot_bodies(self) -> list[int]:
        """A TurtleBot3 on a coloured disc, or (an integrator) a disc of its footprint."""
        disc = self._body(pb.GEOM_CYLINDER, DISC_COLOUR, radius=max(self.model.footprint_radius, 0.2), length=0.02)
        if self.model.urdf is None:
            return [disc]
        from sim_bridge.world import urdf_path

        return [disc, pb.loadURDF(urdf_path(self.model), useFixedBase=True, physicsClientId=self.client)]

    def _body(self, shape: int, rgba: tuple, **size: float) -> int:
        visual = pb.createVisualShape(shape, rgbaColor=rgba, physicsClientId=self.client, **size)
        return pb.createMultiBody(baseVisualShapeIndex=visual, physicsClientId=self.client)


class TeamViewer(LeanNode):
    """Keeps the latest ``/team/markers`` for the window (ROS parameters ``robot``, the
    team's model, and ``markers_topic``), once :meth:`listen` is called: a runner waits
    for the subscription, so the window is open by then."""

    def __init__(self, **node_kwargs) -> None:
        super().__init__("viewer", **node_kwargs)
        self.model = declare_robot(self)
        self.topic = declare(self, "markers_topic", MARKERS_TOPIC, "the MarkerArray to draw")
        self.latest: MarkerArray | None = None

    def listen(self) -> None:
        # depth 1: a window behind the team skips to the latest markers, never queues them
        self.create_subscription(MarkerArray, self.topic, self._on_markers, 1)

    def _on_markers(self, msg: MarkerArray) -> None:
        self.latest = msg


def main(args: list[str] | None = None) -> int:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    os.nice(5)  # the window gives way to the robots' nodes on a busy machine
    rclpy.init(args=args)
    node = TeamViewer()
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    window = TeamWindow(node.model)
    print(WINDOW_OPEN, flush=True)
    hand_over(READY, {"viewer": True})
    try:
        _show(node, executor, window)
        print("viewer: window closed" if not window.is_open() else "viewer: stopped", flush=True)
        if window.is_open():
            pb.disconnect(window.client)
        node.destroy_node()
        rclpy.try_shutdown()
    except Exception as exc:  # the runner tells a crash from a closed window by this
        hand_over(FAILED, {"viewer": f"{type(exc).__name__}: {exc}"})
        raise
    return 0


def _show(node: TeamViewer, executor, window: TeamWindow) -> None:
    """Draw the latest markers until the window closes, Ctrl-C, or the runner's SIGINT."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    try:
        if rclpy.ok():  # not stopped while the window opened
            node.listen()
        while rclpy.ok() and window.is_open():
            executor.spin_once(timeout_sec=1 / FRAME_HZ)
            if node.latest is None:
                continue
            scene, node.latest = scene_of(node.latest), None
            try:
                window.draw(scene)
            except pb.error:  # the window closed while drawing
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass


if __name__ == "__main__":
    sys.exit(main())

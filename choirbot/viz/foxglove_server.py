"""A live Foxglove WebSocket server for a running team, fed :class:`TeamView` s.

Open ``ws://localhost:PORT`` in the Foxglove app (Open connection, Foxglove
WebSocket) and import ``docs/foxglove-layout.json``. Channels:

- ``/team/scene`` (``foxglove.SceneUpdate``): the robots, the graph's edges coloured by
  their error, the target's points; all in ``frame``, so the scene needs no transform.
- ``/team/poses`` (``foxglove.PosesInFrame``): the robots' poses in team order, which
  the 3D panel draws as arrows and a Plot reads as ``/team/poses.poses[i].position.x``.
- ``/team/tf`` (``foxglove.FrameTransforms``): ``frame -> names[i]``, so each robot is a
  named frame (its axes and label in the 3D panel, a frame to follow, the Transforms
  panel), as on a real robot's ``/tf``.
- ``/team/metric`` (JSON): ``{"data", "t", "name", "tol"}``, plotted as
  ``/team/metric.data``, the same path as the recorded bag's ``std_msgs/Float64``.

Every message's log time is the view's sim time, and the server advertises the
``time`` capability and broadcasts that sim time: Foxglove's WebSocket player stamps
live messages with the server's time, not their log time (and without the capability
with its own wall clock), so the plots' axis is sim time, as on a bag recorded with
``use_sim_time``.

The SDK's server runs on its own threads; :meth:`FoxgloveView.publish` only encodes and
queues (per client, bounded, the oldest message dropped for a slow client), and builds
nothing for a channel that no client subscribes to.
"""

from __future__ import annotations

import json
import math
import socket
import time
from collections.abc import Sequence
from typing import Any

import foxglove
from foxglove.channels import FrameTransformsChannel, PosesInFrameChannel, SceneUpdateChannel
from foxglove.messages import (
    ArrowPrimitive,
    Color,
    CylinderPrimitive,
    FrameTransform,
    FrameTransforms,
    LinePrimitive,
    LinePrimitiveLineType,
    Point3,
    Pose,
    PosesInFrame,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    TextPrimitive,
    Timestamp,
    Vector3,
)
from foxglove.websocket import Capability

from choirbot.core.unicycle import yaw_quaternion
from choirbot.core.view import TeamView

SCENE, POSES, TF, METRIC = "/team/scene", "/team/poses", "/team/tf", "/team/metric"
TOPICS = (SCENE, POSES, TF, METRIC)

#: The metric channel's JSON schema: ``data`` as in std_msgs/Float64, so one Plot path
#: serves the live server and a recorded bag.
METRIC_SCHEMA: dict[str, Any] = {
    "title": "choirbot.TeamMetric",
    "type": "object",
    "properties": {
        "data": {"type": ["number", "null"], "description": "the law's metric (m); null when not finite"},
        "t": {"type": "number", "description": "sim time (s)"},
        "name": {"type": ["string", "null"], "description": "the metric in words"},
        "tol": {"type": ["number", "null"], "description": "its tolerance (m)"},
    },
    "required": ["data", "t"],
}

ROBOT_RADIUS = 0.1  # m, a TurtleBot3 Burger's footprint: the default
ROBOT_HEIGHT = 0.1
ROBOT_COLOUR = Color(r=0.2, g=0.45, b=0.9, a=0.9)
HEADING_COLOUR = Color(r=0.95, g=0.95, b=0.95, a=1.0)
TARGET_COLOUR = Color(r=0.2, g=0.2, b=0.2, a=0.5)  # as the markers' (choirbot.viz.markers)
LABEL_COLOUR = Color(r=1.0, g=1.0, b=1.0, a=1.0)
TARGET_RADIUS = 0.04
EDGE_THICKNESS = 0.02
# The messages are immutable: one object serves every robot (building them is most of
# publish()'s cost).
IDENTITY = Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)  # explicit: an absent one decodes as w = 0
TARGET_SIZE = Vector3(x=2 * TARGET_RADIUS, y=2 * TARGET_RADIUS, z=2 * TARGET_RADIUS)


class FoxgloveView:
    """A Foxglove WebSocket server showing one team.

    :param names: the robots' names in team order (their frames on ``/team/tf`` and
        their labels).
    :param port: the TCP port; 0 picks a free one (see :attr:`port`).
    :param host: the address to bind; the default serves this machine only.
    :param frame: the fixed frame everything is drawn in.
    :param radius: the robots' footprint (m).
    """

    def __init__(self, names: Sequence[str], port: int = 8765, host: str = "127.0.0.1", frame: str = "world",
                 radius: float = ROBOT_RADIUS) -> None:  # fmt: skip
        self.names = list(names)
        self.frame = frame
        self.radius = radius
        self._robot_size = Vector3(x=2 * radius, y=2 * radius, z=ROBOT_HEIGHT)
        # A context of its own: its channels reach this server only, and two views (or
        # tests) in one process do not share topics.
        self._context = foxglove.Context()
        self._scene = SceneUpdateChannel(SCENE, context=self._context)
        self._poses = PosesInFrameChannel(POSES, context=self._context)
        self._tf = FrameTransformsChannel(TF, context=self._context)
        self._metric = foxglove.Channel(METRIC, schema=METRIC_SCHEMA, context=self._context)
        self._host = host
        self._server: Any = foxglove.start_server(
            name="choirbot", host=host, port=port, context=self._context, capabilities=[Capability.Time]
        )
        #: The port the server listens on (the one picked when ``port`` was 0).
        self.port: int = self._server.port
        self._closed = False

    @property
    def url(self) -> str:
        """What to open in the Foxglove app."""
        return f"ws://localhost:{self.port}"

    @property
    def watched(self) -> bool:
        """Whether any client subscribes to anything (a view is worth making)."""
        return any(self.subscribed(topic) for topic in TOPICS)

    def subscribed(self, topic: str) -> bool:
        """Whether a client subscribes to ``topic`` now (one of :data:`TOPICS`)."""
        channel = {SCENE: self._scene, POSES: self._poses, TF: self._tf, METRIC: self._metric}[topic]
        return channel.has_sinks()

    def publish(self, view: TeamView) -> None:
        """Send ``view`` to the subscribed clients, stamped with its sim time; without
        subscribers, it costs a few channel checks."""
        if self._closed:
            return
        log_time = max(0, round(view.t * 1e9))
        self._server.broadcast_time(log_time)
        stamp = Timestamp(log_time // 1_000_000_000, log_time % 1_000_000_000)
        if self._poses.has_sinks():
            poses = _poses(view)
            self._poses.log(PosesInFrame(timestamp=stamp, frame_id=self.frame, poses=poses), log_time=log_time)
        if self._tf.has_sinks():
            transforms = [
                FrameTransform(
                    timestamp=stamp,
                    parent_frame_id=self.frame,
                    child_frame_id=self._name(i),
                    translation=Vector3(x=x, y=y, z=z),
                    rotation=_yaw_quaternion(yaw),
                )
                for i, ((x, y, z), yaw) in enumerate(zip(view.positions_3d.tolist(), view.yaws.tolist(), strict=True))
            ]
            self._tf.log(FrameTransforms(transforms=transforms), log_time=log_time)
        if self._scene.has_sinks():
            self._scene.log(self._scene_update(view, stamp), log_time=log_time)
        if self._metric.has_sinks() and view.metric is not None:
            self._metric.log(_metric_json(view), log_time=log_time)

    def _name(self, i: int) -> str:
        return self.names[i] if i < len(self.names) else f"robot_{i}"

    def _scene_update(self, view: TeamView, stamp: Timestamp) -> SceneUpdate:
        """The three entities, replaced whole on every update (same ids): in 3-D, a
        flying team's at its heights."""
        cylinders, arrows, texts = [], [], []
        positions = view.positions_3d
        for i, ((x, y, z), yaw) in enumerate(zip(positions.tolist(), view.yaws.tolist(), strict=True)):
            cylinders.append(
                CylinderPrimitive(
                    pose=Pose(position=Vector3(x=x, y=y, z=z + ROBOT_HEIGHT / 2), orientation=IDENTITY),
                    size=self._robot_size,
                    bottom_scale=1.0,
                    top_scale=1.0,
                    color=ROBOT_COLOUR,
                )
            )
            arrows.append(
                ArrowPrimitive(
                    pose=Pose(position=Vector3(x=x, y=y, z=z + ROBOT_HEIGHT + 0.01), orientation=_yaw_quaternion(yaw)),
                    shaft_length=self.radius,
                    shaft_diameter=0.025,
                    head_length=0.06,
                    head_diameter=0.06,
                    color=HEADING_COLOUR,
                )
            )
            texts.append(
                TextPrimitive(
                    pose=Pose(position=Vector3(x=x, y=y, z=z + ROBOT_HEIGHT + 0.15), orientation=IDENTITY),
                    billboard=True,
                    font_size=14.0,
                    scale_invariant=True,
                    color=LABEL_COLOUR,
                    text=self._name(i),
                )
            )
        points, colours = [], []
        for (i, j), (r, g, b) in zip(view.edges, view.edge_colours(), strict=True):
            a, c = positions[i], positions[j]
            colour = Color(r=r, g=g, b=b, a=1.0)
            points += [Point3(x=float(a[0]), y=float(a[1]), z=float(a[2]) + 0.02),
                       Point3(x=float(c[0]), y=float(c[1]), z=float(c[2]) + 0.02)]  # fmt: skip
            colours += [colour, colour]
        lines = [
            LinePrimitive(
                type=LinePrimitiveLineType.LineList,
                thickness=EDGE_THICKNESS,
                points=points,
                colors=colours,
                color=Color(r=0.5, g=0.5, b=0.5, a=1.0),
            )
        ]
        spheres = [
            SpherePrimitive(
                pose=Pose(position=Vector3(x=x, y=y, z=z or TARGET_RADIUS), orientation=IDENTITY),
                size=TARGET_SIZE,
                color=TARGET_COLOUR,
            )
            for x, y, z in view.target_points_3d.tolist()
        ]

        def entity(entity_id: str, **primitives: Any) -> SceneEntity:
            return SceneEntity(timestamp=stamp, frame_id=self.frame, id=entity_id, **primitives)

        return SceneUpdate(
            entities=[
                entity("robots", cylinders=cylinders, arrows=arrows, texts=texts),
                entity("edges", lines=lines),
                entity("target", spheres=spheres),
            ]
        )

    def close(self, timeout: float = 5.0) -> None:
        """Stop the server and close the channels; idempotent. Returns once the port is
        free again (the SDK's ``stop()`` only asks its thread to let go of it), or after
        ``timeout`` seconds."""
        if self._closed:
            return
        self._closed = True
        self._server.stop()
        for channel in (self._scene, self._poses, self._tf, self._metric):
            channel.close()
        _wait_until_free(self._host, self.port, timeout)

    def __enter__(self) -> FoxgloveView:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _wait_until_free(host: str, port: int, timeout: float) -> None:
    """Poll until ``(host, port)`` can be bound again (a listener still there refuses
    even with ``SO_REUSEADDR``); typically well under a millisecond."""
    try:
        family, kind, _, _, address = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)[0]
    except OSError:
        return
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with socket.socket(family, kind) as probe:
            probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                probe.bind(address)
                return
            except OSError:
                pass
        time.sleep(0.001)


def _yaw_quaternion(yaw: float) -> Quaternion:
    x, y, z, w = yaw_quaternion(yaw)
    return Quaternion(x=x, y=y, z=z, w=w)


def _poses(view: TeamView) -> list[Pose]:
    return [
        Pose(position=Vector3(x=x, y=y, z=z), orientation=_yaw_quaternion(yaw))
        for (x, y, z), yaw in zip(view.positions_3d.tolist(), view.yaws.tolist(), strict=True)
    ]


def _finite_or_none(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


def _metric_json(view: TeamView) -> bytes:
    """Strict JSON (no NaN, which the app's parser refuses): non-finite becomes null."""
    doc = {
        "data": _finite_or_none(view.metric),
        "t": view.t,
        "name": view.metric_name,
        "tol": _finite_or_none(view.tol),
    }
    return json.dumps(doc, allow_nan=False).encode()

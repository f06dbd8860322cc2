"""A team's view as ROS topics for RViz and Foxglove on a ROS 2 install:
``/team/markers`` (visualization_msgs/MarkerArray: the robots, the graph's edges
coloured by their error, where the law takes the team, a caption with time and metric)
and ``/team/metric`` (std_msgs/Float64, the law's convergence metric, to plot).

Markers are in frame :data:`VIEW_FRAME`, the world frame the team is judged in (the
simulator's shared odometry frame, or motion capture's): set RViz's fixed frame (or
Foxglove's display frame) to it. Nothing is built or sent while nobody subscribes.
"""

from __future__ import annotations

import numpy as np
import rclpy.time
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from rclpy.qos import DurabilityPolicy, QoSProfile
from std_msgs.msg import ColorRGBA, Float64
from visualization_msgs.msg import Marker, MarkerArray

from choirbot.core.unicycle import yaw_quaternion
from choirbot.core.view import TeamView
from choirbot.ros.qos import PUBLISHER_DEPTH

MARKERS_TOPIC = "/team/markers"
METRIC_TOPIC = "/team/metric"
VIEW_FRAME = "world"
#: Marker namespaces, one per kind of thing drawn (a viewer tells them apart by these).
ROBOTS, EDGES, TARGET, CAPTION = "robots", "edges", "target", "caption"
ROBOT_COLOUR = (0.15, 0.35, 0.85)
TARGET_COLOUR = (0.2, 0.2, 0.2)
Z = 0.05  # m above the floor: lines and points clear of it


def team_markers(view: TeamView, stamp: Time, frame: str = VIEW_FRAME) -> MarkerArray:
    """The markers of one view; ids are stable, so each message replaces the last."""

    def marker(ns: str, kind: int, marker_id: int = 0) -> Marker:
        m = Marker(ns=ns, id=marker_id, type=kind, action=Marker.ADD)
        m.header.frame_id, m.header.stamp = frame, stamp
        m.pose.orientation.w = 1.0
        return m

    lift = np.array([0.0, 0.0, 0.0 if view.heights is not None else Z])  # a ground team's, clear of the floor
    positions, targets = view.positions_3d + lift, view.target_points_3d + lift
    markers = []
    for i, ((x, y, z), yaw) in enumerate(zip(positions, view.yaws, strict=True)):
        arrow = marker(ROBOTS, Marker.ARROW, i)
        arrow.pose.position.x, arrow.pose.position.y, arrow.pose.position.z = float(x), float(y), float(z)
        q = arrow.pose.orientation
        q.x, q.y, q.z, q.w = yaw_quaternion(yaw)
        arrow.scale.x, arrow.scale.y, arrow.scale.z = 0.3, 0.08, 0.08
        arrow.color = _colour(ROBOT_COLOUR)
        markers.append(arrow)
    lines = marker(EDGES, Marker.LINE_LIST)
    lines.scale.x = 0.03
    for (i, j), colour in zip(view.edges, view.edge_colours(), strict=True):
        lines.points += [_point(positions[i]), _point(positions[j])]
        lines.colors += [_colour(colour)] * 2
    markers.append(lines)
    points = marker(TARGET, Marker.SPHERE_LIST)
    points.scale.x = points.scale.y = points.scale.z = 0.12
    points.color = _colour(TARGET_COLOUR, 0.5)
    points.points = [_point(p) for p in targets]
    markers.append(points)
    caption = marker(CAPTION, Marker.TEXT_VIEW_FACING)
    caption.pose.position = _point([*(view.positions.min(axis=0) - 0.5), Z])
    caption.scale.z = 0.25
    caption.color = _colour((0.0, 0.0, 0.0))
    caption.text = view.caption()
    markers.append(caption)
    return MarkerArray(markers=markers)


def _point(p) -> Point:
    return Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))


def _colour(rgb: tuple[float, float, float], alpha: float = 1.0) -> ColorRGBA:
    return ColorRGBA(r=float(rgb[0]), g=float(rgb[1]), b=float(rgb[2]), a=alpha)


class MarkerPublisher:
    """Publishes views on ``node`` as :data:`MARKERS_TOPIC` and :data:`METRIC_TOPIC`;
    ``latched`` (transient-local) for a recording, as the runner makes every recorded
    topic (:data:`choirbot.ros.qos.OVERRIDABLE`)."""

    def __init__(self, node, frame: str = VIEW_FRAME, latched: bool = False) -> None:
        self.frame = frame
        qos = QoSProfile(depth=PUBLISHER_DEPTH)
        if latched:
            qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
        self.markers = node.create_publisher(MarkerArray, MARKERS_TOPIC, qos)
        self.metric = node.create_publisher(Float64, METRIC_TOPIC, qos)
        #: Messages sent, by topic (a recording's report compares them with its bag).
        self.published = {MARKERS_TOPIC: 0, METRIC_TOPIC: 0}

    @property
    def wanted(self) -> bool:
        """Whether anybody listens (a view costs nothing otherwise)."""
        return self.markers.get_subscription_count() > 0 or self.metric.get_subscription_count() > 0

    def publish(self, view: TeamView) -> None:
        """``view.t`` is the sample's stamp (s), the markers' stamp."""
        if self.markers.get_subscription_count():
            stamp = rclpy.time.Time(nanoseconds=round(view.t * 1e9)).to_msg()
            self.markers.publish(team_markers(view, stamp, self.frame))
            self.published[MARKERS_TOPIC] += 1
        if view.metric is not None and self.metric.get_subscription_count():
            self.metric.publish(Float64(data=view.metric))
            self.published[METRIC_TOPIC] += 1

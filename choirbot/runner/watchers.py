"""Who watches a run besides the runner: its views (RViz markers and a Foxglove server,
fed from the runner's samples), pybullet's window (a process of its own) and the
recorder (``choirbot bag record``, a process of its own). docs/watching.md.
"""

from __future__ import annotations

import logging
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from choirbot.core.view import team_view
from choirbot.errors import ChoirbotError
from choirbot.ros.figures import FAILED, READY
from choirbot.ros.pose import TEAM_STATE_TOPIC
from choirbot.runner.events import Events
from choirbot.runner.monitor import Interrupted, RunError, TeamMonitor
from choirbot.runner.plan import Plan
from choirbot.runner.processes import Child
from choirbot.runner.supervisor import Supervisor, module_argv
from choirbot.viz.markers import MARKERS_TOPIC, METRIC_TOPIC, VIEW_FRAME, MarkerPublisher

if TYPE_CHECKING:
    from choirbot.viz.foxglove_server import FoxgloveView  # foxglove-sdk: imported only for --foxglove

VIEW_RATE_HZ = 10.0  # views (markers, Foxglove, the window) per sim second
RECORDER_SETTLE_SEC = 1.0


class Views:
    """The team's markers and metric on ROS topics (only while subscribed), and with
    ``plan.foxglove`` a live Foxglove server: fed the first sample of every
    :data:`VIEW_RATE_HZ` period of sim time, only while somebody watches."""

    def __init__(self, plan: Plan, monitor: TeamMonitor, events: Events) -> None:
        self.plan, self.monitor = plan, monitor
        self.markers = MarkerPublisher(monitor, VIEW_FRAME, latched=plan.record is not None)
        self.foxglove: FoxgloveView | None = None
        self._last_view = -1  # the period of the latest view
        self._foxglove_level: int | None = None
        if plan.foxglove is not None:
            self._start_foxglove(events)

    def _start_foxglove(self, events: Events) -> None:
        from choirbot.viz.foxglove_server import FoxgloveView

        # a client gone without a goodbye would log a line per message still queued to
        # it; the level is put back as it was when the run ends
        logger = logging.getLogger("foxglove")
        self._foxglove_level = logger.level
        logger.setLevel(logging.CRITICAL)
        try:
            self.foxglove = FoxgloveView(self.plan.scenario.robots, port=self.plan.foxglove, frame=VIEW_FRAME,
                                         radius=self.plan.scenario.model.footprint_radius)  # fmt: skip
        except RuntimeError as exc:  # the port is taken
            self.close()
            raise RunError(f"--foxglove {self.plan.foxglove}: {exc} (0 picks a free port)") from None
        events.note(f"Foxglove: open {self.foxglove.url} in the Foxglove app (layout: docs/foxglove-layout.json)")

    def show(self, t: float, states: np.ndarray) -> None:
        """A sample to every view that wants it, the first of each period of sim time."""
        start = self.monitor.recording.times[0]
        period = math.floor((t - start) * VIEW_RATE_HZ + 1e-6)  # counted, not summed: no drift
        if period <= self._last_view or not (self.markers.wanted or (self.foxglove and self.foxglove.watched)):
            return
        self._last_view = period
        scenario = self.plan.scenario
        view = team_view(t, states, scenario, self.plan.convergence, scenario.tolerance_m, start)
        self.markers.publish(view)
        if self.foxglove is not None:
            self.foxglove.publish(view)

    def close(self) -> None:
        if self.foxglove is not None:
            self.foxglove.close()
        if self._foxglove_level is not None:
            logging.getLogger("foxglove").setLevel(self._foxglove_level)
            self._foxglove_level = None


class Window:
    """pybullet's window (``gui``), in a process of its own: its closing is the user's
    request to stop the run."""

    def __init__(self, supervisor: Supervisor, params_file: Path) -> None:
        self.child: Child = supervisor.start("viewer", module_argv("choirbot.viz.gui", "--params-file",
                                                                   str(params_file)))  # fmt: skip

    def check(self, figures: dict[str, dict]) -> None:
        """Raise once the window's process has ended: closed by its user (as Ctrl-C),
        never open, or crashed (as it handed over: ``figures``)."""
        if self.child.returncode is None:
            return
        if not figures.get(READY, {}).get("viewer"):
            raise RunError(f"the pybullet window did not open:\n{self.child.log_tail()}")
        if "viewer" in figures.get(FAILED, {}):
            raise RunError(f"the pybullet window's process failed:\n{self.child.log_tail(10)}")
        raise Interrupted("the pybullet window was closed")


class Recorder:
    """``record``: ``/clock``, every agent's topics and the team's view, to MCAP."""

    def __init__(self, plan: Plan, supervisor: Supervisor) -> None:
        self.path: Path = plan.record
        self.topics = recorded_topics(plan)
        argv = [sys.executable, "-m", "choirbot.cli", "bag", "record", "--use-sim-time", "-o", str(self.path),
                *self.topics]  # fmt: skip
        self.child = supervisor.start("recorder", argv, required=True)

    @staticmethod
    def ready(figures: dict[str, dict]) -> bool:
        """Whether it has matched every publisher (as it handed over: ``figures``):
        discovery is pairwise, this process seeing the recorder's subscriptions does not
        mean every publisher does yet."""
        return bool(figures.get(READY, {}).get("recorder"))

    def report(self, published: dict[str, int]) -> dict:
        """Per recorded topic: messages in the bag against ``published``, what its
        publishers said they sent."""
        from choirbot.ros.bag import bag_summary

        try:
            in_bag = bag_summary(self.path)["topics"]
        except ChoirbotError as exc:  # a bag cut short: the run keeps the rest of its report
            return {"file": str(self.path), "error": str(exc)}
        topics = {t: {"recorded": in_bag.get(t, {}).get("count", 0), "published": published.get(t)}
                  for t in self.topics}  # fmt: skip
        lost = sum(max(0, (r["published"] or 0) - r["recorded"]) for r in topics.values())
        return {"file": str(self.path), "topics": topics, "lost": lost}


def recorded_topics(plan: Plan) -> list[str]:
    """Topics ``record`` writes: /clock, every agent's topics (its odometry, its
    guidance's input, its robot's command, its neighbour data, and with a safety filter
    the nominal command and the sensed robots: of a robot that is not exposed, only
    those that are there), and the team's view; and, when a robot is not exposed, the
    team's states (``/team/state``), which a bag's trajectories are read from then."""
    sc = plan.scenario
    model = sc.model
    names = [sc.input, *([plan.pipeline.input_of("safety")] if sc.safety is not None else [])]
    robots = ["odom", *([model.command_topic] if model.needs_controller else [])]
    robots += ["sensed_robots"] if sc.safety is not None else []
    agents = [f"/{ns}/{name}" for ns in sc.namespaces for name in names]
    agents += [plan.law.guidance.wire.topic(i) for i in range(sc.n) if plan.data_on_dds(i)]  # the neighbour data
    agents += [f"/{robot}/{name}" for robot in sc.robots for name in robots]
    hidden = {f"/{sc.robot_name(i)}/{name}" for i in set(range(sc.n)) - plan.exposed
              for name in ("odom", model.command_topic)}  # fmt: skip
    team = [TEAM_STATE_TOPIC] if hidden else []
    return ["/clock", *(t for t in agents if t not in hidden), *team, MARKERS_TOPIC, METRIC_TOPIC]

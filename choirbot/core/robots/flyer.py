"""Robots that fly: they start on the floor, take off to a height, move in space, and
land; served as Crazyswarm2 serves real Crazyflies (:mod:`sim_bridge.crazyswarm`)."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from choirbot.core.naming import agent_index
from choirbot.core.robots.model import RobotModel, Scenario
from choirbot.errors import ScenarioError

#: Crazyswarm2's default rate of a flyer's ``pose`` (its firmware's logging), Hz.
CRAZYSWARM_POSE_RATE_HZ = 10.0


@dataclass(frozen=True)
class FlyingModel(RobotModel):
    """A robot that flies: its law's input is filtered before its controller turns it
    into setpoints, a rehearsal keeps its setpoints' rate, and its watchdog lands it."""

    dims: int = 3
    takeoff_height_m: float | None = 1.0
    filters_input: bool = True
    rehearsal_keeps_rate: bool = True

    def simulator_parameters(self, scenario: Scenario, clock_hz: float) -> dict[str, Any]:
        """It takes off as spawned, and its pose is served at Crazyswarm2's 10 Hz or
        just below (a whole number of clock ticks apart)."""
        return {"takeoff_heights_m": scenario.takeoff_heights.tolist(),
                "pose_rate_hz": clock_hz / max(1, math.ceil(clock_hz / CRAZYSWARM_POSE_RATE_HZ - 1e-9))}  # fmt: skip

    def refuse(self, scenario: Scenario) -> None:
        """Flyers start on the floor, with their own names and takeoff heights, and
        (yet) no ground-truth pose source."""
        n = scenario.n
        if scenario.pose_source == "ground_truth":
            raise ScenarioError(
                "pose_source ground_truth: not yet for a flying team (docs/quadrotors.md); leave it out"
            )
        if np.any(scenario.initial_positions[:, 2] != 0):
            raise ScenarioError("initial.positions: flyers start on the floor, so their z must be 0 (they take off to "
                                "takeoff_height_m)")  # fmt: skip
        names = scenario.robot_names
        if names is not None and not (
            isinstance(names, list) and len(names) == n and len(set(names)) == n
            and all(isinstance(name, str) and re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", name) for name in names)
        ):  # fmt: skip
            raise ScenarioError(f"robot_names must name each of the N = {n} flyers once, each a ROS name "
                                f"(a letter, then letters, digits or '_'), got {names!r}")  # fmt: skip
        taken = [name for name in names or () if name == "all" or agent_index(name) is not None]
        if taken:
            raise ScenarioError(f"robot_names: {taken} are taken ('all' is the team's services, agent_i an agent's "
                                "namespace): name the flyers otherwise")  # fmt: skip
        h = np.atleast_1d(np.asarray(scenario.takeoff_height_m, dtype=float))
        if h.ndim != 1 or len(h) not in (1, n) or not np.all(np.isfinite(h) & (h > 0)):
            raise ScenarioError(f"takeoff_height_m must be a positive height (m), or one per flyer (N = {n}), "
                                f"got {scenario.takeoff_height_m!r}")  # fmt: skip


#: A Crazyflie 2.x (choirbot.core.quadrotor): it takes Crazyswarm2's full-state
#: setpoints, which its controller makes of the guidance's 3-D velocity.
CRAZYFLIE = FlyingModel(
    "crazyflie",
    input="velocity",
    command_topic="cmd_full_state",
    max_speed=1.0,
    footprint_radius=0.06,
    worlds={
        "rigid": "sim_bridge.quadrotor_world:QuadrotorWorld",
        "kinematic": "sim_bridge.point_flyers:PointFlyerWorld",
    },
    codec="choirbot.ros.commands:FullStateCodec",
    port="sim_bridge.crazyswarm:CrazyswarmPort",
    watchdog="choirbot.safety.watchdog:FlyerWatchdog",
    default_controller="choirbot.controller:FullStateController",
    max_acceleration=5.0,  # its controller's tilt bound, 30 degrees: g tan 30 = 5.7 m/s^2, rounded down
    other_inputs=("acceleration",),  # ChoiRbot's bearing formation of quadrotors
    physics_hz=240.0,
    robot_names="cf{}",
    stop_services=("notify_setpoints_stop", "land"),
    # a landing is no zero command, to be undone by the next: not for a stall of a
    # loaded machine (seen: 0.25 s in a rehearsal beside two busy loops)
    watchdog_timeout_s=1.0,
    rehearsal={"cmd_vel_timeout_sec": 0.0},
)

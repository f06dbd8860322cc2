"""The simulator's options, read once from its node's ROS parameters and checked: the
rest of the simulator reads them here, never a parameter.

Parameters: ``robot`` (the model, ``turtlebot3_burger`` by default), ``mode`` (its
world, one of :attr:`RobotModel.modes <choirbot.core.robots.RobotModel.modes>`: for
a TurtleBot3 ``dynamic``, wheels and contacts, the default, or ``kinematic``,
unicycles integrated exactly, for large teams; ``integrator`` for the integrators),
``physics_rate_hz`` (200), ``clock_rate_hz`` (100; /clock and the command update),
``odom_rate_hz`` (50), ``real_time_factor`` (1.0), ``paused`` (false: start stepping
at once), ``pause_at_sec`` (pause once sim time reaches it; negative, the default:
never), ``cmd_vel_timeout_sec`` (0.5 s of sim time without a command stops a robot,
whatever its command topic; 0: never), ``sensing_range_m`` (0, off: see
:mod:`sim_bridge.simulator`), ``lockstep`` (false; the robots' nodes must send one
command per clock step, so odometry is then published every step), ``frame_prefix``,
``publish_tf``, ``odom_from_start``, ``publish_ground_truth`` (false),
``team_state_rate_hz`` (0, off: every robot's state in one message on
``/team/state``, for watchers of the whole team), ``mocap_rate_hz`` (0, off;
:class:`~sim_bridge.mocap.MocapStandIn` reads the rest of the motion capture's) and
``lockstep_timeout_sec`` (2.0 wall seconds: :class:`~sim_bridge.lockstep.LockstepGate`).
Each rate must be a whole multiple of the next.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rclpy.node import Node

from choirbot.core.robots import RobotModel
from choirbot.errors import ParameterError
from choirbot.ros.params import declare, declare_positive, declare_robot, require_non_negative
from choirbot.ros.pose import TEAM_STATE_TOPIC


@dataclass(frozen=True)
class SimulatorOptions:
    """What the simulator's parameters ask for (see the module docstring)."""

    model: RobotModel
    mode: str  # the model's world (RobotModel.worlds)
    physics_rate_hz: float
    clock_rate_hz: float
    odom_rate_hz: float  # in lockstep the clock's: nodes compute every step from that step's odometry
    lockstep: bool
    real_time_factor: float  # sim s per wall s (0: no cap, in lockstep)
    lockstep_timeout_sec: float
    paused: bool
    pause_at_ns: int | None
    watchdog_ns: int | None  # sim time without a command that stops a robot
    frame_prefix: bool
    publish_tf: bool
    odom_from_start: bool
    ground_truth: bool
    sensing_range: float  # m; 0: off
    team_state_rate_hz: float  # 0: off
    mocap: bool
    substeps: int  # physics steps per clock tick
    odom_every: int  # clock ticks per odometry message
    team_every: int  # clock ticks per team state (0: none)
    tick_ns: int  # sim time of a clock tick

    @classmethod
    def declared(cls, node: Node) -> SimulatorOptions:
        """The options ``node``'s parameters give, declared.

        :raises ParameterError: for a value out of its range, rates that are no whole
            multiples, or a world the model has not.
        """
        fqn = node.get_fully_qualified_name()
        rates = {
            name: declare_positive(node, name, default, text)
            for name, default, text in (
                ("physics_rate_hz", 200.0, "physics steps per sim second"),
                ("clock_rate_hz", 100.0, "/clock messages (and command updates) per sim second"),
                ("odom_rate_hz", 50.0, "odometry messages per robot per sim second"),
            )
        }
        lockstep = declare(node, "lockstep", False, "advance only when every robot's command is in")
        rtf = declare(node, "real_time_factor", 1.0, "sim seconds per wall second (lockstep: at most; 0: no cap)")
        if not (rtf > 0 or (lockstep and rtf == 0)) or math.isinf(rtf):
            raise ParameterError(
                f"{fqn}: parameter 'real_time_factor' must be positive (or 0, no cap, with lockstep), got {rtf}"
            )
        late_after = declare_positive(
            node, "lockstep_timeout_sec", 2.0, "longest wall-time wait for a robot's command (lockstep)"
        )
        if lockstep:
            rates["odom_rate_hz"] = rates["clock_rate_hz"]
        paused = declare(node, "paused", False, "start with physics paused (see /unpause_physics)")
        pause_at = declare(node, "pause_at_sec", -1.0, "pause physics once sim time reaches this (s); < 0: never")
        timeout = require_non_negative(
            node,
            "cmd_vel_timeout_sec",
            declare(node, "cmd_vel_timeout_sec", 0.5, "no cmd_vel this long stops a robot (sim s); 0: never"),
            "never, as a real TurtleBot3",
        )
        flags = {
            name: declare(node, parameter, False, text)
            for name, parameter, text in (
                ("frame_prefix", "frame_prefix", "frames <ns>/odom, <ns>/base_footprint"),
                ("publish_tf", "publish_tf", "odom -> base_footprint on /tf"),
                ("odom_from_start", "odom_from_start", "odometry starts at zero at the spawn"),
                ("ground_truth", "publish_ground_truth", "/<ns>/ground_truth (world frame)"),
            )
        }
        sensing_range = require_non_negative(
            node, "sensing_range_m", declare(node, "sensing_range_m", 0.0, "sensed_robots within this (m); 0: off"),
            "off",
        )  # fmt: skip
        substeps = whole_ratio(node, rates, "physics_rate_hz", "clock_rate_hz")
        odom_every = whole_ratio(node, rates, "clock_rate_hz", "odom_rate_hz")
        team_rate = rates["team_state_rate_hz"] = require_non_negative(
            node,
            "team_state_rate_hz",
            declare(node, "team_state_rate_hz", 0.0, f"{TEAM_STATE_TOPIC} messages per sim second (0: off)"),
            "off",
        )
        team_every = whole_ratio(node, rates, "clock_rate_hz", "team_state_rate_hz") if team_rate else 0
        mocap = bool(declare(node, "mocap_rate_hz", 0.0, "motion capture (Hz); 0: off"))
        model = declare_robot(node)
        mode = declare(node, "mode", "", f"world: one of {list(model.modes)} (default: the first)") or model.modes[0]
        if mode not in model.modes:
            raise ParameterError(f"{fqn}: parameter 'mode' must be one of {list(model.modes)} for a {model.name}, "
                                 f"got {mode!r}")  # fmt: skip
        least = model.least_physics_hz(mode)
        if least is not None and rates["physics_rate_hz"] < least - 1e-9:
            raise ParameterError(f"{fqn}: parameter 'physics_rate_hz' must be at least {least:g} for a {model.name} "
                                 f"in the {mode} world, got {rates['physics_rate_hz']:g}")  # fmt: skip
        return cls(
            model=model,
            mode=mode,
            **rates,
            lockstep=lockstep,
            real_time_factor=rtf,
            lockstep_timeout_sec=late_after,
            paused=paused,
            pause_at_ns=round(pause_at * 1e9) if pause_at >= 0 else None,
            watchdog_ns=round(timeout * 1e9) if timeout > 0 else None,
            **flags,
            sensing_range=sensing_range,
            mocap=mocap,
            substeps=substeps,
            odom_every=odom_every,
            team_every=team_every,
            tick_ns=round(1e9 / rates["clock_rate_hz"]),
        )

    @property
    def physics_dt_sec(self) -> float:
        """Sim seconds of a physics step: the world's."""
        return self.tick_ns * 1e-9 / self.substeps

    @property
    def wall_per_tick(self) -> float:
        """Wall seconds of a clock tick at the real-time factor (0: no cap)."""
        return self.tick_ns * 1e-9 / self.real_time_factor if self.real_time_factor > 0 else 0.0


def whole_ratio(node: Node, rates: dict[str, float], fast: str, slow: str) -> int:
    """``fast / slow`` as an integer: the steps of one happen on a whole number of the other's.

    :raises ParameterError: naming both parameters, when it is not one.
    """
    ratio = rates[fast] / rates[slow]
    if ratio < 1 or abs(ratio - round(ratio)) > 1e-9:
        raise ParameterError(
            f"{node.get_fully_qualified_name()}: parameter '{fast}' ({rates[fast]:g}) must be a whole "
            f"multiple of '{slow}' ({rates[slow]:g})"
        )
    return round(ratio)

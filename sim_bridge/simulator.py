"""The simulator node: one world, any number of robots, ROS 2 topics like Gazebo's.

Per robot ``<ns>``: publishes ``/<ns>/odom`` (nav_msgs/Odometry, frame ``odom``, child
``base_footprint``, pose in the world frame, twist in the body frame) and subscribes
its command topic, by the ``robot`` model (:data:`choirbot.core.robots.ROBOTS`):
``/<ns>/cmd_vel`` (geometry_msgs/Twist, or TwistStamped with
``enable_stamped_cmd_vel``, as a Jazzy TurtleBot3) for a TurtleBot3, ``/<ns>/velocity`` or
``/<ns>/acceleration`` (geometry_msgs/Vector3, world frame) for a single or double
integrator (whose odometry has yaw 0, so its twist is in the world frame too), and
for a Crazyflie what Crazyswarm2's server serves (:mod:`sim_bridge.crazyswarm`:
``cmd_full_state`` in, ``pose`` and /tf out, ``takeoff``, ``land`` and ``go_to``, and
``/all/...``); a flyer takes off to ``takeoff_heights_m`` as it is spawned, or
with 0 waits on the floor for a takeoff call. With ``sensing_range_m`` set, also publishes ``/<ns>/sensed_robots``
(choirbot_interfaces/SensedRobots: the other robots within that range, a range
sensor's view, with each odometry message). As real TurtleBot3s in a lab (parameters
in :data:`choirbot.core.robots.REAL_TURTLEBOT3`) it can prefix the robots' frames by
their namespaces, broadcast ``odom -> base_footprint`` on ``/tf`` (tf2_msgs/TFMessage),
start each robot's odometry at zero where it was spawned, publish the ground truth on
``/<ns>/ground_truth``, truncate and clamp commands as the robot's firmware does, and
publish motion capture (:mod:`sim_bridge.mocap`) and the whole team's state on
``/team/state`` (choirbot_interfaces/TeamState). Publishes ``/clock``; offers
``/spawn_robot`` (choirbot_interfaces/srv/SpawnRobot) and Gazebo's
``/pause_physics`` and ``/unpause_physics`` (std_srvs/Empty), and spawns the robots its
parameters list at start (``spawn_namespaces``, ``spawn_poses``). Counts the steps at
which robots touch (pybullet's contacts) and logs them at shutdown.

The sim clock it publishes is what every other node runs on. Free-running (the
default, like Gazebo) it steps on a steady wall-clock timer, ``real_time_factor`` sim
seconds per wall second, whatever the robots' nodes manage. In ``lockstep`` it
publishes a step's /clock and odometry, then waits until every robot's cmd_vel for that
step has arrived before it integrates the next: trajectories then depend on the data
alone, not on the machine's load. ``real_time_factor`` caps the pace (0: none).
"""

from __future__ import annotations

import math
import sys
import time
from collections import Counter
from collections.abc import Callable
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time as TimeMsg
from choirbot_interfaces.msg import SensedRobots, TeamState
from choirbot_interfaces.srv import SpawnRobot
from crazyflie_interfaces.msg import FullState
from geometry_msgs.msg import Pose, TransformStamped, TwistStamped, Vector3
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidNamespaceException
from rclpy.parameter import Parameter
from rclpy.qos import QoSDurabilityPolicy, QoSProfile
from rclpy.time import Time
from rclpy.validate_namespace import validate_namespace
from rosgraph_msgs.msg import Clock as ClockMsg
from std_srvs.srv import Empty
from tf2_msgs.msg import TFMessage

from choirbot.core.frames import odometry_from_start
from choirbot.core.metrics import contacts_until
from choirbot.core.pace import PaceLog
from choirbot.core.robots import CRAZYSWARM_POSE_RATE_HZ, EXACT_MODES
from choirbot.core.safety import sensed_within
from choirbot.core.unicycle import quantize_command, yaw_quaternion
from choirbot.errors import ParameterError
from choirbot.ros.cdr import OdometryWriter, clock_bytes, read_twist, read_vector3
from choirbot.ros.commands import declare_stamped, twist_type
from choirbot.ros.node import LeanNode
from choirbot.ros.params import declare, declare_robot, require_non_negative, require_positive
from choirbot.ros.pose import GROUND_TRUTH_TOPIC, TEAM_STATE_QOS, TEAM_STATE_TOPIC
from choirbot.ros.qos import OVERRIDABLE, PUBLISHER_DEPTH, TEAM_QOS, Liveliness, publish_counted
from choirbot.ros.signed import TWINS
from choirbot.ros.spin import log_counts, log_published, run_nodes

from .crazyswarm import CrazyswarmServer
from .figures import CONTACTS, FLIGHT, LATE_STEPS, PACE
from .mocap import WORLD_FRAME, MocapStandIn
from .modes import WORLDS
from .world import RobotState

#: Lockstep: wall seconds after which a step's odometry is sent again to robots that
#: have not answered it.
RESEND_SEC = 0.25
#: Lockstep: wall seconds a robot's command may take before it is counted late while
#: its sender is alive (choirbot.ros.qos.Liveliness), or before its
#: first (which comes with the last of its nodes' start-up): a sender that is only slow
#: is waited for; one that died, only ``lockstep_timeout_sec``. It outlasts
#: choirbot.communicator's ALIVE_WAIT_SEC.
ALIVE_COMMAND_WAIT_SEC = 12.0

# Late joiners get the latest time; as for every topic, PUBLISHER_DEPTH samples kept for retransmission.
CLOCK_QOS = QoSProfile(depth=PUBLISHER_DEPTH, durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)


class Simulator(LeanNode):
    """ROS node around one of :data:`sim_bridge.modes.WORLDS` (see module docstring).

    Parameters: ``robot`` (the model, ``turtlebot3_burger`` by default), ``mode`` (its
    world: for a TurtleBot3 ``dynamic``, wheels and contacts, the default, or
    ``kinematic``, unicycles integrated exactly, for large teams; ``integrator`` for
    the integrators), ``physics_rate_hz`` (200), ``clock_rate_hz`` (100; /clock and the
    command update), ``odom_rate_hz`` (50), ``real_time_factor`` (1.0), ``paused``
    (false: start stepping at once), ``pause_at_sec`` (pause once sim time reaches it;
    negative, the default: never), ``cmd_vel_timeout_sec`` (0.5 s of sim time without
    a command stops a robot, whatever its command topic; 0: never), ``enable_stamped_cmd_vel``
    (false: a TurtleBot3's cmd_vel is Twist; true: TwistStamped), ``sensing_range_m`` (0, off:
    see the module docstring), ``lockstep`` (false; see the module
    docstring: the robots' nodes must send one command per clock step, so odometry is
    then published every step), ``frame_prefix``, ``publish_tf``, ``odom_from_start``,
    ``publish_ground_truth`` (false), ``team_state_rate_hz`` (0, off: every robot's state
    in one message on ``/team/state``, for watchers of the whole team), ``spawn_namespaces``
    and ``spawn_poses`` (the robots to spawn at start), for flyers ``takeoff_heights_m``
    (where each takes off to as spawned; 0: it waits for a takeoff call) and
    ``pose_rate_hz`` (``/<name>/pose``, Crazyswarm2's 10 Hz), ``command_step``,
    ``firmware_max_linear``, ``firmware_max_angular`` (0: none), the motion capture's (``mocap_rate_hz``, 0: off;
    :class:`~sim_bridge.mocap.MocapStandIn`) and ``lockstep_timeout_sec`` (2.0 wall seconds: a robot
    whose commands' sender has gone, later than this, is counted late and no longer
    waited for, until its commands come back; its last command is kept until the
    watchdog stops it; a robot whose sender is alive, or before its first command, is
    waited for up to ``ALIVE_COMMAND_WAIT_SEC``; ``lockstep_senders``, per robot of
    ``spawn_namespaces``, the topic of the agent's node whose liveliness counts when a
    watchdog of the robot's, in the simulator's process, stands between them: the
    agent's ``cmd_vel_agent``). Each rate must be a
    whole multiple of the next. In lockstep the command readers are the team's
    (:data:`choirbot.ros.qos.TEAM_QOS`, transient local: a first command is never lost
    to discovery), so only writers that offer as much are heard (the toolbox's nodes);
    free-running, any ROS 2 writer is (a teleoperator).
    """

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__("simulator", **node_kwargs)
        rates = {
            name: require_positive(self, name, declare(self, name, default, text))
            for name, default, text in (
                ("physics_rate_hz", 200.0, "physics steps per sim second"),
                ("clock_rate_hz", 100.0, "/clock messages (and command updates) per sim second"),
                ("odom_rate_hz", 50.0, "odometry messages per robot per sim second"),
            )
        }
        self.lockstep: bool = declare(self, "lockstep", False, "advance only when every robot's command is in")
        rtf = declare(self, "real_time_factor", 1.0, "sim seconds per wall second (lockstep: at most; 0: no cap)")
        if not (rtf > 0 or (self.lockstep and rtf == 0)) or math.isinf(rtf):
            raise ParameterError(
                f"{self.get_fully_qualified_name()}: parameter 'real_time_factor' must be positive "
                f"(or 0, no cap, with lockstep), got {rtf}"
            )
        self._late_after_sec = require_positive(
            self,
            "lockstep_timeout_sec",
            declare(self, "lockstep_timeout_sec", 2.0, "longest wall-time wait for a robot's command (lockstep)"),
        )
        if self.lockstep:
            rates["odom_rate_hz"] = rates["clock_rate_hz"]  # nodes compute every step from that step's odometry
        self.paused: bool = declare(self, "paused", False, "start with physics paused (see /unpause_physics)")
        pause_at = declare(self, "pause_at_sec", -1.0, "pause physics once sim time reaches this (s); < 0: never")
        self._pause_at_ns: int | None = round(pause_at * 1e9) if pause_at >= 0 else None
        timeout = require_non_negative(
            self,
            "cmd_vel_timeout_sec",
            declare(self, "cmd_vel_timeout_sec", 0.5, "no cmd_vel this long stops a robot (sim s); 0: never"),
            "never, as a real TurtleBot3",
        )
        self._watchdog_ns = round(timeout * 1e9) if timeout > 0 else None
        self.frame_prefix: bool = declare(self, "frame_prefix", False, "frames <ns>/odom, <ns>/base_footprint")
        self.publish_tf: bool = declare(self, "publish_tf", False, "odom -> base_footprint on /tf")
        self.odom_from_start: bool = declare(self, "odom_from_start", False, "odometry starts at zero at the spawn")
        self.ground_truth: bool = declare(self, "publish_ground_truth", False, "/<ns>/ground_truth (world frame)")
        self.sensing_range: float = require_non_negative(
            self,
            "sensing_range_m",
            declare(self, "sensing_range_m", 0.0, "sensed_robots within this (m); 0: off"),
            "off",
        )
        self._substeps = self._ratio(rates, "physics_rate_hz", "clock_rate_hz")
        self._odom_every = self._ratio(rates, "clock_rate_hz", "odom_rate_hz")
        team_rate = require_non_negative(
            self,
            "team_state_rate_hz",
            declare(self, "team_state_rate_hz", 0.0, f"{TEAM_STATE_TOPIC} messages per sim second (0: off)"),
            "off",
        )
        rates["team_state_rate_hz"] = team_rate
        self._team_every = self._ratio(rates, "clock_rate_hz", "team_state_rate_hz") if team_rate else 0
        self._team_tick = -1  # the step of the latest team state
        self._tick_ns = round(1e9 / rates["clock_rate_hz"])
        self.mocap = MocapStandIn(self) if declare(self, "mocap_rate_hz", 0.0, "motion capture (Hz); 0: off") else None
        self.model = declare_robot(self)
        self._firmware = self._declare_firmware() if self.model.unicycle else None  # a TurtleBot3's board
        self.takeoff_heights = self._declare_takeoff_heights()
        robot = self.model.name
        self.stamped = declare_stamped(self)
        mode = declare(self, "mode", "", f"world: one of {list(self.model.modes)} (default: the first)")
        mode = mode or self.model.modes[0]
        if mode not in self.model.modes:
            raise ParameterError(
                f"{self.get_fully_qualified_name()}: parameter 'mode' must be one of {list(self.model.modes)} "
                f"for a {robot}, got {mode!r}"
            )
        least = None if mode in EXACT_MODES else self.model.physics_hz
        if least is not None and rates["physics_rate_hz"] < least - 1e-9:
            raise ParameterError(f"{self.get_fully_qualified_name()}: parameter 'physics_rate_hz' must be at least "
                                 f"{least:g} for a {robot} in the {mode} world, "
                                 f"got {rates['physics_rate_hz']:g}")  # fmt: skip
        self.world = WORLDS[mode](self._tick_ns * 1e-9 / self._substeps, self.model)
        self.sim_time_ns = 0
        self._ticks = 0
        # Lockstep: robots waited for, those whose command for this step is in, when the
        # step was published (wall, monotonic), and how often each robot was late.
        self._waiting_for: set[str] = set()
        self._arrived: set[str] = set()
        self._late: set[str] = set()
        self._commanded: set[str] = set()  # robots whose commands have come at least once
        self._liveliness = Liveliness(self)  # lockstep: whether each robot's commands' sender is alive
        self._senders: dict[str, str] = {}  # robots whose sender is behind a watchdog: its topic
        self._step_published_at: float | None = None
        self._next_due = 0.0
        self._resent = 0
        self._wall_per_tick = self._tick_ns * 1e-9 / rtf if rtf > 0 else 0.0
        self._rtf = rtf
        self.pace = PaceLog() if rtf > 0 else None  # a paced run: whether it kept its pace
        self.late_steps: Counter[str] = Counter()
        self._odom_pubs: dict[str, Any] = {}
        self._truth_pubs: dict[str, Any] = {}
        self._writers: dict[str, tuple[OdometryWriter, OdometryWriter]] = {}  # odom, ground truth
        self._start: dict[str, tuple[float, float, float]] = {}  # spawn poses (odom_from_start)
        self._sensed_pubs: dict[str, Any] = {}
        #: Per pair of robots in contact, its runs of consecutive clock ticks, [first, last]
        #: (tick k ends at k clock periods of sim time): a run counts its contacts up to its end.
        self.contact_runs: dict[str, list[list[int]]] = {}
        self._last_cmd_ns: dict[str, int] = {}
        self.watchdog_stops = 0
        self.published: Counter[str] = Counter()
        self.rejected_commands = 0
        self._clock_pub = self.create_publisher(ClockMsg, "/clock", CLOCK_QOS)
        self._tf_pub = self.create_publisher(TFMessage, "/tf", PUBLISHER_DEPTH) if self.publish_tf else None
        self._team_pub = self.create_publisher(TeamState, TEAM_STATE_TOPIC, TEAM_STATE_QOS) if team_rate else None
        # A whole team's requests may arrive at once, before this node spins: keep them all.
        self.create_service(SpawnRobot, "/spawn_robot", self._spawn, qos_profile=QoSProfile(depth=1000))
        self.create_service(Empty, "/pause_physics", lambda req, res: self._set_paused(True, res))
        self.create_service(Empty, "/unpause_physics", lambda req, res: self._set_paused(False, res))
        self.crazyswarm = None
        if self.model.flies:  # served as Crazyswarm2 serves real ones
            rates["pose_rate_hz"] = require_positive(
                self,
                "pose_rate_hz",
                declare(self, "pose_rate_hz", CRAZYSWARM_POSE_RATE_HZ, "each flyer's /<name>/pose per sim second"),
            )
            self._pose_every = self._ratio(rates, "clock_rate_hz", "pose_rate_hz")
            self.crazyswarm = CrazyswarmServer(self, self.world, self._on_command, self.published, self._stamp)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        if self.lockstep:  # steps come from the commands; this timer paces and catches late robots
            self.create_timer(min(self._wall_per_tick or 0.05, 0.05), self._lockstep_timer, clock=steady)
        else:
            self.create_timer(self._wall_per_tick, self._tick, clock=steady)
        try:
            self._spawn_from_parameters()
        except ParameterError:
            self.destroy_node()  # the world and the node's entities, made by now
            raise
        self._publish_clock()
        pace = "no cap" if rtf == 0 else f"{rtf:g}"
        self.get_logger().info(
            f"world ready: physics {rates['physics_rate_hz']:g} Hz, clock {rates['clock_rate_hz']:g} Hz, "
            f"odom {rates['odom_rate_hz']:g} Hz, real-time factor {pace}"
            + (", lockstep" if self.lockstep else "")
            + (", paused" if self.paused else "")
        )

    def _ratio(self, rates: dict[str, float], fast: str, slow: str) -> int:
        """``fast / slow`` as an integer: the steps of one happen on a whole number of the other's."""
        ratio = rates[fast] / rates[slow]
        if ratio < 1 or abs(ratio - round(ratio)) > 1e-9:
            raise ParameterError(
                f"{self.get_fully_qualified_name()}: parameter '{fast}' ({rates[fast]:g}) must be a whole "
                f"multiple of '{slow}' ({rates[slow]:g})"
            )
        return round(ratio)

    def _declare_takeoff_heights(self) -> dict[str, float]:
        """Where each flyer takes off to as it is spawned (m), by namespace (\"\": any other
        robot's): one height for every one, or one for each of ``spawn_namespaces``."""
        heights = declare(self, "takeoff_heights_m", [0.0], "flyers take off to these heights (m) as spawned; "
                          "0: wait on the floor for a takeoff call")  # fmt: skip
        for h in heights:
            require_non_negative(self, "takeoff_heights_m", h, "wait for a takeoff call")
        if len(heights) == 1:
            return {"": heights[0]}
        names = self._parameter_overrides.get("spawn_namespaces")
        names = list(names.value) if names is not None else []
        if len(heights) != len(names):
            raise ParameterError(f"{self.get_fully_qualified_name()}: parameter 'takeoff_heights_m' must hold one "
                                 f"height, or one per robot of 'spawn_namespaces' ({len(names)}), "
                                 f"got {len(heights)}")  # fmt: skip
        return {"": heights[0], **dict(zip(names, heights, strict=True))}

    def _declare_firmware(self) -> Callable[[float, float], tuple[float, float]] | None:
        """A TurtleBot3's own handling of its commands, as its board's: ``command_step``
        (m/s and rad/s; 0.01 on a TurtleBot3, 0: exact) and the firmware's limits
        ``firmware_max_linear``/``firmware_max_angular`` (0: the model's)."""
        step = require_non_negative(
            self,
            "command_step",
            declare(self, "command_step", 0.0, "commands truncated to multiples of this (0: exact)"),
            "exact",
        )
        limits = [
            require_non_negative(
                self,
                f"firmware_max_{kind}",
                declare(self, f"firmware_max_{kind}", 0.0, f"firmware {kind} speed limit (0: the model's)"),
                "the model's limit",
            )
            for kind in ("linear", "angular")
        ]
        if not (step or any(limits)):
            return None
        v_max, w_max = limits[0] or math.inf, limits[1] or math.inf

        def firmware(v: float, w: float) -> tuple[float, float]:
            v, w = min(max(v, -v_max), v_max), min(max(w, -w_max), w_max)
            return quantize_command(v, w, step) if step else (v, w)

        return firmware

    def report(self) -> None:
        if self.model.flies:
            phases = {name: self.world.phases(name) for name in self.world.names}
            log_counts(self, FLIGHT, {**phases, "clamped_motor_steps": self.world.clamped_motors})
        self.get_logger().info(
            f"at t = {self.sim_time_ns * 1e-9:.2f} s: {self.world.clamped_commands} commands clamped to the "
            f"robot's limits, {self.rejected_commands} dropped (NaN/inf), {self.watchdog_stops} watchdog stops"
        )
        if self.lockstep:
            log_counts(self, LATE_STEPS, self.late_steps)
        if self.pace is not None:
            log_counts(self, PACE, {"target": self._rtf, **self.pace.figures()})
        so_far = contacts_until(self.contact_runs, self._tick_ns, self.sim_time_ns)
        log_counts(self, CONTACTS, {**so_far, "tick_ns": self._tick_ns, "runs": self.contact_runs})
        log_published(self, self.published)

    def destroy_node(self) -> None:
        super().destroy_node()  # reports first (LeanNode)
        self.world.close()

    def _set_paused(self, paused: bool, response: Empty.Response) -> Empty.Response:
        self.paused = paused
        if paused and self.pace is not None:
            self.pace.pause()
        if not paused and self._step_published_at is not None:
            self._step_published_at = time.monotonic()  # time paused is nobody's lateness
        self.get_logger().info(f"physics {'paused' if paused else 'running'} at t = {self.sim_time_ns * 1e-9:.3f} s")
        return response

    def _spawn(
        self, request: SpawnRobot.Request, response: SpawnRobot.Response, check_overlap: bool = True
    ) -> SpawnRobot.Response:
        response.success, response.message = False, self._spawn_problem(request, check_overlap)
        if response.message:
            self.get_logger().error(f"spawn refused: {response.message}")
            return response
        name = request.robot_namespace.strip("/")
        self.world.add_robot(name, request.x, request.y, request.yaw)
        self._last_cmd_ns[name] = self.sim_time_ns
        self._odom_pubs[name] = self.create_publisher(
            Odometry, f"/{name}/odom", PUBLISHER_DEPTH, qos_overriding_options=OVERRIDABLE
        )
        self._start[name] = (request.x, request.y, request.yaw)
        child = self.frame(name, "base_footprint")
        self._writers[name] = (OdometryWriter(self.frame(name, "odom"), child), OdometryWriter(WORLD_FRAME, child))
        if self.ground_truth:
            self._truth_pubs[name] = self.create_publisher(
                Odometry, f"/{name}/{GROUND_TRUTH_TOPIC}", PUBLISHER_DEPTH, qos_overriding_options=OVERRIDABLE
            )
        if self.mocap is not None:
            self.mocap.add(name)
        if self.sensing_range > 0:
            self._sensed_pubs[name] = self.create_publisher(
                SensedRobots, f"/{name}/sensed_robots", PUBLISHER_DEPTH, qos_overriding_options=OVERRIDABLE
            )
        topic = f"/{name}/{self.model.command_topic}"
        qos = TEAM_QOS if self.lockstep else 10  # see the class's docstring
        sender = self._senders.get(name)  # the agent's last node, behind the robot's watchdog
        alive = {"event_callbacks": self._liveliness.callbacks(name)} if self.lockstep and not sender else {}
        # serialized (choirbot.ros.cdr): a command per robot and step
        if self.model.unicycle:
            on_twist = lambda data, name=name: self._on_command(name, *read_twist(data, self.stamped))  # noqa: E731
            reader = self.create_subscription(twist_type(self.stamped), topic, on_twist, qos, raw=True, **alive)
        elif self.crazyswarm is not None:
            reader = self.crazyswarm.add(name, qos, alive)
            height = self.takeoff_heights.get(name, self.takeoff_heights[""])
            if height > 0:
                self.world.takeoff(name, height)
        else:
            on_vector = lambda data, name=name: self._on_command(name, *read_vector3(data)[:2])  # noqa: E731
            reader = self.create_subscription(Vector3, topic, on_vector, qos, raw=True, **alive)
        if self.lockstep and sender:  # the watchdog lives here, with its robot: its agent's liveliness is what counts
            kind = TwistStamped if self.model.unicycle else FullState if self.model.flies else Vector3
            reader = self.create_subscription(TWINS[kind], sender, lambda _: None, TEAM_QOS, raw=True,
                                              event_callbacks=self._liveliness.callbacks(name))  # fmt: skip
        self._liveliness.watch(name, reader)
        response.success, response.message = True, f"spawned {name} at ({request.x:.3f}, {request.y:.3f})"
        self.get_logger().info(response.message)
        return response

    def _spawn_from_parameters(self) -> None:
        """The robots of ``spawn_namespaces`` at ``spawn_poses`` (x, y, yaw of each, in
        a row), created with the world as a Gazebo world file's models are: a team of a
        thousand costs no thousand service calls.

        :raises ParameterError: for poses that do not match the names, or a robot that
            cannot be spawned (the reason named, as ``/spawn_robot`` answers it).
        """
        if "spawn_namespaces" not in self._parameter_overrides:
            return
        fqn = self.get_fully_qualified_name()
        names = declare(self, "spawn_namespaces", Parameter.Type.STRING_ARRAY, "robots to spawn at start")
        senders = declare(
            self, "lockstep_senders", [""], "per robot: the topic of its agent's last node, if not its own"
        )
        self._senders = {name: topic for name, topic in zip(names, senders, strict=False) if topic}
        poses = declare(self, "spawn_poses", Parameter.Type.DOUBLE_ARRAY, "x, y, yaw of each robot to spawn")
        if len(poses) != 3 * len(names):
            raise ParameterError(
                f"{fqn}: parameter 'spawn_poses' must hold 3 numbers (x, y, yaw) per robot of "
                f"'spawn_namespaces' ({len(names)} robots: {3 * len(names)} numbers), got {len(poses)}"
            )
        rows = np.reshape(poses, (-1, 3))
        xy = rows[:, :2]
        for k, (x, y, yaw) in enumerate(rows.tolist()):
            request = SpawnRobot.Request(robot_namespace=names[k], x=x, y=y, yaw=yaw)
            # Overlaps checked here at once (against each other robot's spawn pose), not robot by robot.
            gaps = np.hypot(*(xy[:k] - xy[k]).T) if k else np.array([np.inf])
            close = int(np.argmin(gaps))
            if gaps[close] < 2 * self.model.footprint_radius:
                raise ParameterError(
                    f"{fqn}: cannot spawn {names[k]!r} at ({x:.3f}, {y:.3f}): it "
                    + self._overlap(names[close], float(gaps[close]))
                )
            response = self._spawn(request, SpawnRobot.Response(), check_overlap=False)
            if not response.success:
                raise ParameterError(f"{fqn}: cannot spawn {names[k]!r}: {response.message}")

    def _spawn_problem(self, request: SpawnRobot.Request, check_overlap: bool = True) -> str:
        name = request.robot_namespace.strip("/")
        if not all(math.isfinite(v) for v in (request.x, request.y, request.yaw)):
            return f"pose of {name!r} must be finite, got ({request.x}, {request.y}, {request.yaw})"
        try:
            validate_namespace("/" + name)
        except InvalidNamespaceException as exc:
            return f"robot_namespace {request.robot_namespace!r} is not a valid ROS namespace: {exc}"
        if name in self._odom_pubs:
            return f"a robot with namespace {name!r} already exists"
        for other in self.world.names if check_overlap else ():
            s = self.world.state(other)
            gap = math.hypot(s.x - request.x, s.y - request.y)
            if gap < 2 * self.model.footprint_radius:
                return f"{name!r} at ({request.x:.3f}, {request.y:.3f}) " + self._overlap(other, gap)
        return ""

    def _overlap(self, other: str, gap: float) -> str:
        """Why a robot ``gap`` metres from ``other`` cannot be spawned."""
        radius = self.model.footprint_radius
        return f"would overlap {other!r} ({gap:.3f} m apart, less than two footprint radii = {2 * radius:g} m)"

    def _on_command(self, name: str, *command: float) -> None:
        """A robot's command: (v, w) of a cmd_vel, the (x, y) of a velocity or
        acceleration, or a flyer's full-state setpoint (position, velocity, acceleration)."""
        if not all(math.isfinite(c) for c in command):
            self.rejected_commands += 1
            self.get_logger().warning(
                f"dropped {self.model.command_topic} with NaN/inf for {name} ({self.rejected_commands} so far)",
                throttle_duration_sec=5.0,
            )
            return
        if self._firmware is not None:
            command = self._firmware(*command)
        self.world.set_command(name, *command)
        self._last_cmd_ns[name] = self.sim_time_ns
        if self.lockstep:
            self._arrived.add(name)
            self._commanded.add(name)
            if name in self._late:
                self._late.discard(name)
                self.get_logger().info(f"lockstep: {name}'s commands are back; waiting for it again")
            self._advance_if_ready()

    def _lockstep_timer(self) -> None:
        if self.paused:
            return
        if self._step_published_at is None:  # just unpaused (or spawned): show this step to the robots
            self._publish_step()
            return
        overdue = sorted(self._waiting_for - self._arrived)
        waited = time.monotonic() - self._step_published_at
        late_after = self._late_after_sec
        if not set(overdue) <= self._commanded or (  # start-up's end; or slow, not dead
            waited > late_after and any(self._liveliness.alive(name) for name in overdue)
        ):
            late_after = max(late_after, ALIVE_COMMAND_WAIT_SEC)
        if overdue and waited > self._resent * RESEND_SEC + RESEND_SEC:
            # A robot whose nodes missed this step's odometry (discovery still settling
            # at start-up) gets it again; nodes ignore a step they have done.
            self._resent += 1
            self._publish_robots(overdue)
        if overdue and waited > late_after:
            for name in overdue:
                self.late_steps[name] += 1
            self._late.update(overdue)
            self.get_logger().warning(
                f"lockstep: no {self.model.command_topic} from {overdue} within {late_after:g} s (wall) at "
                f"t = {self.sim_time_ns * 1e-9:.3f} s: counted late, not waited for until they send again"
            )
            self._waiting_for -= set(overdue)
        self._advance_if_ready()

    def _advance_if_ready(self) -> None:
        """Integrate the next step once every robot waited for has sent its command, and
        the pace allows it."""
        if self.paused or self._step_published_at is None or not self._waiting_for <= self._arrived:
            return
        now = time.monotonic()
        if now < self._next_due:
            return  # the timer comes back for it
        self._next_due = max(self._next_due + self._wall_per_tick, now - 0.1)  # catch up, within reason
        self._tick()

    def _publish_step(self) -> None:
        """Lockstep: the current step's /clock and odometry, then wait for the commands."""
        self._publish_clock()
        self._publish_robots(list(self._odom_pubs))
        self._arrived.clear()
        self._resent = 0
        self._waiting_for = set(self._odom_pubs) - self._late
        self._step_published_at = time.monotonic()
        self._publish_team()
        self._pause_if_due()

    def _pause_if_due(self) -> None:
        """``pause_at_sec``: stop once the step at that time has been published, so that a
        fault can be injected at that step exactly, however far behind its injector runs."""
        if self._pause_at_ns is not None and self.sim_time_ns >= self._pause_at_ns:
            self._pause_at_ns = None
            self._publish_team(now=True)  # its watchers see the step it paused at
            self._set_paused(True, Empty.Response())

    def _tick(self) -> None:
        if self.paused:
            return
        self._watchdog()
        self.world.step(self._substeps)
        self._count_contacts()
        self.sim_time_ns += self._tick_ns
        self._ticks += 1
        if self.pace is not None:
            self.pace.tick(self.sim_time_ns, time.monotonic())
        if self.mocap is not None:
            self.mocap.tick(self._ticks)
        if self.crazyswarm is not None and self._ticks % self._pose_every == 0:
            self.crazyswarm.publish_poses()
        if self.lockstep:
            self._publish_step()
            return
        self._publish_clock()
        if self._ticks % self._odom_every == 0:
            self._publish_robots(list(self._odom_pubs))
        self._publish_team()
        self._pause_if_due()

    def _count_contacts(self) -> None:
        touching = self.world.touching()
        tick = self._ticks + 1  # the tick this step ends
        pairs = [f"{a}-{b}" for a, b in touching]
        new = sorted(p for p in pairs if p not in self.contact_runs)
        for pair in pairs:
            runs = self.contact_runs.setdefault(pair, [])
            if runs and runs[-1][1] == tick - 1:
                runs[-1][1] = tick
            else:
                runs.append([tick, tick])
        if new:
            self.get_logger().warning(f"contact at t = {self.sim_time_ns * 1e-9:.2f} s: {', '.join(new)}")

    def _watchdog(self) -> None:
        """Stop robots whose commands stopped arriving (``cmd_vel_timeout_sec``; a real
        TurtleBot3 does not: with 0, nor does the simulator)."""
        if self._watchdog_ns is None:
            return
        for name, last_ns in self._last_cmd_ns.items():
            if self.sim_time_ns - last_ns > self._watchdog_ns and self.world.stop(name):
                self.watchdog_stops += 1
                self.get_logger().warning(
                    f"no {self.model.command_topic} for {name} in {self._watchdog_ns * 1e-9:g} s of sim time: "
                    "stopped it"
                )

    def _stamp(self) -> TimeMsg:
        return Time(nanoseconds=self.sim_time_ns).to_msg()

    def _publish_clock(self) -> None:
        publish_counted(self._clock_pub, clock_bytes(self.sim_time_ns), self.published)

    def _publish_robots(self, names: list[str]) -> None:
        """Odometry (and, with sensing, sensed robots) of ``names`` at the current step."""
        states = {name: self.world.state(name) for name in self._odom_pubs}
        for name in names:
            self._publish_odom(name, states[name])
        if self._sensed_pubs and names:
            everyone = list(states)
            index = {name: k for k, name in enumerate(everyone)}
            # where each is: in the plane, or a flyer in 3-D
            where = np.array([(states[n].x, states[n].y, states[n].z)[: self.model.dims] for n in everyone])
            for name in names:
                in_range = sensed_within(where, index[name], self.sensing_range)
                self._publish_sensed(name, states, [everyone[k] for k in in_range])

    def _publish_team(self, now: bool = False) -> None:
        """The whole team's state (``team_state_rate_hz``; with ``now``, whatever the rate),
        in the world frame, once per step at most."""
        due = self._team_every and (now or self._ticks % self._team_every == 0)
        if not due or self._team_tick == self._ticks:
            return
        self._team_tick = self._ticks
        names = list(self._odom_pubs)
        states = [self.world.state(name) for name in names]
        msg = TeamState(names=names)
        msg.header.stamp, msg.header.frame_id = self._stamp(), WORLD_FRAME
        for field in ("x", "y", "yaw", "v", "vy", "w", "z", "vz"):
            setattr(msg, field, [getattr(s, field) for s in states])
        publish_counted(self._team_pub, msg, self.published)

    def frame(self, name: str, frame: str) -> str:
        """A robot's frame, prefixed by its namespace with ``frame_prefix`` as a namespaced TurtleBot3's."""
        return f"{name}/{frame}" if self.frame_prefix else frame

    def _publish_odom(self, name: str, s: RobotState) -> None:
        """Odometry in the robot's ``odom`` frame (the world's, or with ``odom_from_start``
        the spawn pose's, as a real robot's starts at zero), the same transform on /tf,
        and the ground truth in the world frame. Serialized (:mod:`choirbot.ros.cdr`):
        every robot's, every step."""
        x, y, yaw = s.x, s.y, s.yaw
        if self.odom_from_start:
            x, y, yaw = odometry_from_start(self._start[name], (x, y, yaw))
        odom, truth = self._writers[name]
        _, _, qz, qw = yaw_quaternion(yaw)  # base_footprint: the heading, its twist's frame (a flyer's tilt left out)
        data = odom.pack(self.sim_time_ns, x, y, qz, qw, s.v, s.vy, s.w, s.z, s.vz)
        publish_counted(self._odom_pubs[name], data, self.published)
        if self._tf_pub is not None:
            tf = TransformStamped(child_frame_id=self.frame(name, "base_footprint"))
            tf.header.stamp, tf.header.frame_id = self._stamp(), self.frame(name, "odom")
            tf.transform.translation.x, tf.transform.translation.y, tf.transform.translation.z = x, y, s.z
            tf.transform.rotation.z, tf.transform.rotation.w = qz, qw
            publish_counted(self._tf_pub, TFMessage(transforms=[tf]), self.published)
        if name in self._truth_pubs:
            _, _, qz, qw = yaw_quaternion(s.yaw)
            data = truth.pack(self.sim_time_ns, s.x, s.y, qz, qw, s.v, s.vy, s.w, s.z, s.vz)
            publish_counted(self._truth_pubs[name], data, self.published)

    def _publish_sensed(self, name: str, states: dict[str, RobotState], sensed: list[str]) -> None:
        """What ``name``'s range sensor sees: each robot in range, pose and world velocity."""
        msg = SensedRobots(range=self.sensing_range, names=sensed)
        msg.header.stamp = self._stamp()
        msg.header.frame_id = "odom"
        for other in sensed:
            s = states[other]
            pose = Pose()
            pose.position.x, pose.position.y, pose.position.z = s.x, s.y, s.z
            q = pose.orientation
            q.x, q.y, q.z, q.w = yaw_quaternion(s.yaw)
            c, sn = math.cos(s.yaw), math.sin(s.yaw)
            msg.poses.append(pose)
            msg.velocities.append(Vector3(x=c * s.v - sn * s.vy, y=sn * s.v + c * s.vy, z=s.vz))
        publish_counted(self._sensed_pubs[name], msg, self.published)


def main(args: list[str] | None = None) -> int:
    return run_nodes([Simulator], args)


if __name__ == "__main__":
    sys.exit(main())

"""The simulator node: one world, any number of robots, ROS 2 topics like Gazebo's.

Per robot ``<ns>``: publishes ``/<ns>/odom`` (nav_msgs/Odometry, frame ``odom``, child
``base_footprint``, pose in the world frame, twist in the body frame) and takes its
command as its model's port serves it (:attr:`RobotModel.port
<choirbot.core.robots.RobotModel.port>`, :mod:`sim_bridge.ports`): ``/<ns>/cmd_vel``
(geometry_msgs/Twist, or TwistStamped with ``enable_stamped_cmd_vel``, as a Jazzy
TurtleBot3) for a TurtleBot3, ``/<ns>/velocity`` or ``/<ns>/acceleration``
(geometry_msgs/Vector3, world frame) for a single or double integrator (whose odometry
has yaw 0, so its twist is in the world frame too), and for a Crazyflie what
Crazyswarm2's server serves (:mod:`sim_bridge.crazyswarm`: ``cmd_full_state`` in,
``pose`` and /tf out, ``takeoff``, ``land`` and ``go_to``, and ``/all/...``); a flyer
takes off to ``takeoff_heights_m`` as it is spawned, or with 0 waits on the floor for
a takeoff call. With ``sensing_range_m`` set, also publishes ``/<ns>/sensed_robots``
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
step has arrived before it integrates the next (:mod:`sim_bridge.lockstep`):
trajectories then depend on the data alone, not on the machine's load.
``real_time_factor`` caps the pace (0: none).
"""

from __future__ import annotations

import math
import sys
import time
from collections import Counter
from typing import Any

from builtin_interfaces.msg import Time as TimeMsg
from choirbot_interfaces.msg import TeamCommand
from choirbot_interfaces.srv import SpawnRobot
from rclpy.clock import Clock, ClockType
from rclpy.qos import QoSProfile
from std_srvs.srv import Empty

from choirbot.core.pace import PaceLog
from choirbot.core.references import resolved
from choirbot.errors import ParameterError
from choirbot.ros.node import LeanNode
from choirbot.ros.qos import TEAM_QOS, Liveliness
from choirbot.ros.signed import TWINS
from choirbot.ros.spin import log_counts, log_published, run_nodes

from .contacts import ContactLog
from .figures import CONTACTS, LATE_STEPS, PACE
from .lockstep import LockstepGate
from .mocap import MocapStandIn
from .options import SimulatorOptions
from .ports import PortHost, RobotPort
from .publishers import CLOCK_QOS, Publishers, stamp
from .spawning import SpawnList, spawn_problem
from .world import World

__all__ = ["CLOCK_QOS", "Simulator", "main"]  # CLOCK_QOS: what a reader of /clock asks for


class Simulator(LeanNode):
    """ROS node around one of its model's worlds (see the module docstring).

    Parameters: the options' (:mod:`sim_bridge.options`), the port's
    (:mod:`sim_bridge.ports`; for a TurtleBot3 ``enable_stamped_cmd_vel``,
    ``command_step``, ``firmware_max_linear``, ``firmware_max_angular``; for flyers
    ``takeoff_heights_m`` and ``pose_rate_hz``), the motion capture's
    (:class:`~sim_bridge.mocap.MocapStandIn`), ``spawn_namespaces`` and ``spawn_poses``
    (the robots to spawn at start) and ``lockstep_senders`` (per robot of
    ``spawn_namespaces``, the topic of the agent's node whose liveliness counts when a
    watchdog of the robot's, in the simulator's process, stands between them: the
    agent's ``cmd_vel_agent``) and ``command_batches`` (per robot, the topic its group's
    commands come on in one message, choirbot_interfaces/TeamCommand, instead of its own:
    :mod:`choirbot.ros.group_commands`; that topic's liveliness is then its sender's) and
    ``state_batches`` (per robot, the topic its state goes on with its group's at every
    step, choirbot_interfaces/TeamState, besides its odometry: :mod:`choirbot.ros.group_states`)
    and ``exposed`` (of those, the robots that have odometry of their own: the others'
    state goes with their group's alone, as their commands come).
    In lockstep the command readers are the team's
    (:data:`choirbot.ros.qos.TEAM_QOS`, transient local: a first command is never lost
    to discovery), so only writers that offer as much are heard (the toolbox's nodes);
    free-running, any ROS 2 writer is (a teleoperator). A robot's last command is kept
    until ``cmd_vel_timeout_sec`` of sim time stops it.
    """

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__("simulator", **node_kwargs)
        self.options = options = SimulatorOptions.declared(self)
        self.model = options.model
        self.paused = options.paused
        self._pause_at_ns = options.pause_at_ns
        self.published: Counter[str] = Counter()
        self.sim_time_ns = 0
        self._ticks = 0
        self.mocap = MocapStandIn(self) if options.mocap else None
        self.world: World = resolved(self.model.worlds[options.mode])(options.physics_dt_sec, self.model)
        self.gate = LockstepGate(options.lockstep_timeout_sec, options.wall_per_tick)
        self._liveliness = Liveliness(self)  # lockstep: whether each robot's commands' sender is alive
        self._senders: dict[str, str] = {}  # robots whose sender is behind a watchdog: its topic
        self._command_batches: dict[str, str] = {}  # robots whose commands come with their group's: its topic
        self._state_batches: dict[str, str] = {}  # robots whose states go with their group's too: its topic
        self._hidden: frozenset[str] = frozenset()  # of those, robots without odometry of their own
        self.pace = PaceLog() if options.real_time_factor > 0 else None  # a paced run: whether it kept its pace
        self.contacts = ContactLog()
        self._last_cmd_ns: dict[str, int] = {}
        self.watchdog_stops = 0
        self.rejected_commands = 0
        self.outputs = Publishers(self, self.world, options, self.published)
        # A whole team's requests may arrive at once, before this node spins: keep them all.
        self.create_service(SpawnRobot, "/spawn_robot", self._spawn, qos_profile=QoSProfile(depth=1000))
        self.create_service(Empty, "/pause_physics", lambda req, res: self._set_paused(True, res))
        self.create_service(Empty, "/unpause_physics", lambda req, res: self._set_paused(False, res))
        host = PortHost(self, self.world, options, self.on_command, self.published, self.stamp)
        try:
            self.port: RobotPort = resolved(self.model.port)(host)
        except ParameterError:  # its own parameters: the world made for it goes with the node
            self.world.close()
            raise
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        if options.lockstep:  # steps come from the commands; this timer paces and catches late robots
            self.create_timer(min(options.wall_per_tick or 0.05, 0.05), self._lockstep_timer, clock=steady)
        else:
            self.create_timer(options.wall_per_tick, self._tick, clock=steady)
        try:
            self._spawn_from_parameters()
        except ParameterError:
            self.destroy_node()  # the world and the node's entities, made by now
            raise
        self.outputs.clock(self.sim_time_ns)
        rtf = options.real_time_factor
        self.get_logger().info(
            f"world ready: physics {options.physics_rate_hz:g} Hz, clock {options.clock_rate_hz:g} Hz, "
            f"odom {options.odom_rate_hz:g} Hz, real-time factor {'no cap' if rtf == 0 else f'{rtf:g}'}"
            + (", lockstep" if options.lockstep else "")
            + (", paused" if self.paused else "")
        )

    @property
    def lockstep(self) -> bool:
        return self.options.lockstep

    def stamp(self) -> TimeMsg:
        """The current sim time, as a message's stamp."""
        return stamp(self.sim_time_ns)

    def report(self) -> None:
        self.port.report()
        self.get_logger().info(
            f"at t = {self.sim_time_ns * 1e-9:.2f} s: {self.world.clamped_commands} commands clamped to the "
            f"robot's limits, {self.rejected_commands} dropped (NaN/inf), {self.watchdog_stops} watchdog stops"
        )
        if self.lockstep:
            log_counts(self, LATE_STEPS, self.gate.late_steps)
        if self.pace is not None:
            log_counts(self, PACE, {"target": self.options.real_time_factor, **self.pace.figures()})
        log_counts(self, CONTACTS, self.contacts.figures(self.options.tick_ns, self.sim_time_ns))
        log_published(self, self.published)

    def destroy_node(self) -> None:
        super().destroy_node()  # reports first (LeanNode)
        self.world.close()

    def _set_paused(self, paused: bool, response: Empty.Response) -> Empty.Response:
        self.paused = paused
        if paused and self.pace is not None:
            self.pace.pause()
        if not paused:
            self.gate.resume(time.monotonic())
        self.get_logger().info(f"physics {'paused' if paused else 'running'} at t = {self.sim_time_ns * 1e-9:.3f} s")
        return response

    def _spawn(
        self, request: SpawnRobot.Request, response: SpawnRobot.Response, check_overlap: bool = True
    ) -> SpawnRobot.Response:
        """``/spawn_robot``: a robot in the world, its publishers and its port's subscriptions."""
        problem = spawn_problem(request, self.world, self.outputs, self.model.footprint_radius, check_overlap)
        response.success, response.message = False, problem
        if response.message:
            self.get_logger().error(f"spawn refused: {response.message}")
            return response
        name = request.robot_namespace.strip("/")
        self.world.add_robot(name, request.x, request.y, request.yaw)
        self._last_cmd_ns[name] = self.sim_time_ns
        self.outputs.add(name, request.x, request.y, request.yaw, own_topics=name not in self._hidden)
        if name in self._state_batches:
            self.outputs.batch(name, self._state_batches[name])
        if self.mocap is not None:
            self.mocap.add(name)
        self._subscribe(name)
        response.success, response.message = True, f"spawned {name} at ({request.x:.3f}, {request.y:.3f})"
        self.get_logger().info(response.message)
        return response

    def _subscribe(self, name: str) -> None:
        """Robot ``name``'s command, through the model's port; in lockstep with its
        sender's liveliness watched: the command's own, or, with a watchdog of the robot's
        in between (``lockstep_senders``), that of the signed twin its agent sends it."""
        if not self.lockstep:
            self.port.add(name, 10, {})  # see the class's docstring
            return
        batch = self._command_batches.get(name)
        if batch is not None:  # the group's, subscribed once, its liveliness the group's
            if batch not in self._liveliness:
                self._liveliness.subscribe(batch, lambda events: self.create_subscription(
                    TeamCommand, batch, self._on_batch, TEAM_QOS, event_callbacks=events))  # fmt: skip
            return
        sender = self._senders.get(name)
        if sender is None:
            self._liveliness.subscribe(name, lambda events: self.port.add(name, TEAM_QOS, {"event_callbacks": events}))
            return
        self.port.add(name, TEAM_QOS, {})
        twin = TWINS[self.port.codec.twin_of]
        self._liveliness.subscribe(name, lambda events: self.create_subscription(
            twin, sender, lambda _: None, TEAM_QOS, raw=True, event_callbacks=events))  # fmt: skip

    def _spawn_from_parameters(self) -> None:
        """The robots the parameters list (:class:`~sim_bridge.spawning.SpawnList`).

        :raises ParameterError: for poses that do not match the names, or a robot that
            cannot be spawned (the reason named, as ``/spawn_robot`` answers it).
        """
        spawns = SpawnList.declared(self)
        if spawns is None:
            return
        self._senders, self._state_batches = spawns.senders, spawns.state_batches
        self._command_batches, self._hidden = spawns.command_batches, spawns.hidden
        fqn = self.get_fully_qualified_name()
        for request in spawns.requests(fqn, self.model.footprint_radius):
            response = self._spawn(request, SpawnRobot.Response(), check_overlap=False)
            if not response.success:
                raise ParameterError(f"{fqn}: cannot spawn {request.robot_namespace!r}: {response.message}")

    def _on_batch(self, msg: TeamCommand) -> None:
        """A group's commands (:mod:`choirbot.ros.group_commands`), each as its robot's own."""
        width, values = msg.width, msg.values
        for k, name in enumerate(msg.names):
            if name in self._command_batches:
                self.on_command(name, *values[k * width : (k + 1) * width])
            else:
                self.rejected_commands += 1
                self.get_logger().warning(f"dropped a command for {name!r} in a group's: no such robot of a group",
                                          throttle_duration_sec=5.0)  # fmt: skip

    def _sender_alive(self, name: str) -> bool:
        """Whether robot ``name``'s commands' sender is alive: its agent's node's, or its group's."""
        return self._liveliness.alive(self._command_batches.get(name, name))

    def on_command(self, name: str, *command: float) -> None:
        """A robot's command's numbers, as its port read them: (v, w) of a cmd_vel, the
        (x, y) of a velocity or acceleration, or a flyer's full-state setpoint
        (position, velocity, acceleration)."""
        if not all(math.isfinite(c) for c in command):
            self.rejected_commands += 1
            self.get_logger().warning(
                f"dropped {self.model.command_topic} with NaN/inf for {name} ({self.rejected_commands} so far)",
                throttle_duration_sec=5.0,
            )
            return
        self.world.set_command(name, *self.port.applied(command))
        self._last_cmd_ns[name] = self.sim_time_ns
        if self.lockstep:
            if self.gate.arrive(name):
                self.get_logger().info(f"lockstep: {name}'s commands are back; waiting for it again")
            self._advance_if_ready()

    def _lockstep_timer(self) -> None:
        if self.paused:
            return
        if self.gate.opened_at is None:  # just unpaused (or spawned): show this step to the robots
            self._publish_step()
            return
        overdue = self.gate.look(time.monotonic(), self._sender_alive)
        if overdue.resend:
            # A robot whose nodes missed this step's odometry (discovery still settling
            # at start-up) gets it again; nodes ignore a step they have done.
            self.outputs.robots(overdue.resend, self.sim_time_ns)
        if overdue.late:
            self.get_logger().warning(
                f"lockstep: no {self.model.command_topic} from {overdue.late} within {overdue.waited_for:g} s (wall) "
                f"at t = {self.sim_time_ns * 1e-9:.3f} s: counted late, not waited for until they send again"
            )
        self._advance_if_ready()

    def _advance_if_ready(self) -> None:
        """Integrate the next step once every robot waited for has sent its command, and
        the pace allows it (else the timer comes back for it)."""
        if not self.paused and self.gate.due(time.monotonic()):
            self._tick()

    def _publish_step(self) -> None:
        """Lockstep: the current step's /clock and odometry, then wait for the commands."""
        self.outputs.clock(self.sim_time_ns)
        self.outputs.robots(self.outputs.names, self.sim_time_ns)
        self.gate.open(self.outputs.names, time.monotonic())
        self.outputs.team(self._ticks, self.sim_time_ns)
        self._pause_if_due()

    def _pause_if_due(self) -> None:
        """``pause_at_sec``: stop once the step at that time has been published, so that a
        fault can be injected at that step exactly, however far behind its injector runs."""
        if self._pause_at_ns is not None and self.sim_time_ns >= self._pause_at_ns:
            self._pause_at_ns = None
            self.outputs.team(self._ticks, self.sim_time_ns, now=True)  # its watchers see the step it paused at
            self._set_paused(True, Empty.Response())

    def _tick(self) -> None:
        if self.paused:
            return
        self._watchdog()
        self.world.step(self.options.substeps)
        new = self.contacts.add(self.world.touching(), self._ticks + 1)  # the tick this step ends
        if new:
            self.get_logger().warning(f"contact at t = {self.sim_time_ns * 1e-9:.2f} s: {', '.join(new)}")
        self.sim_time_ns += self.options.tick_ns
        self._ticks += 1
        if self.pace is not None:
            self.pace.tick(self.sim_time_ns, time.monotonic())
        if self.mocap is not None:
            self.mocap.tick(self._ticks)
        self.port.tick(self._ticks)
        if self.lockstep:
            self._publish_step()
            return
        self.outputs.clock(self.sim_time_ns)
        if self._ticks % self.options.odom_every == 0:
            self.outputs.robots(self.outputs.names, self.sim_time_ns)
        self.outputs.team(self._ticks, self.sim_time_ns)
        self._pause_if_due()

    def _watchdog(self) -> None:
        """Stop robots whose commands stopped arriving (``cmd_vel_timeout_sec``; a real
        TurtleBot3 does not: with 0, nor does the simulator)."""
        timeout_ns = self.options.watchdog_ns
        if timeout_ns is None:
            return
        for name, last_ns in self._last_cmd_ns.items():
            if self.sim_time_ns - last_ns > timeout_ns and self.world.stop(name):
                self.watchdog_stops += 1
                self.get_logger().warning(
                    f"no {self.model.command_topic} for {name} in {timeout_ns * 1e-9:g} s of sim time: stopped it"
                )


def main(args: list[str] | None = None) -> int:
    return run_nodes([Simulator], args)


if __name__ == "__main__":
    sys.exit(main())

"""Run a scenario end to end, in place of ``ros2 launch``: ``choirbot run SCENARIO``.

Loads the scenario and its law (:mod:`choirbot.runner.laws`), says what the law has to
say about it (the formation law: whether its target is infinitesimally rigid), starts
the simulator (paused), spawns one robot per agent, starts every agent's nodes, waits
until the ROS graph is complete, unpauses, watches the team until the law's
convergence metric has stayed under its tolerance for the hold time (in sim seconds)
or the duration runs out, stops everything, and writes a results folder. Exit code 0
when the run converged, or, for a law that names no convergence metric, when it ran
its whole duration.

Process layouts (``--layout``): ``single`` (default: the simulator and every agent's
nodes in one process, one executor), ``per-agent`` (the simulator, and one process per
agent holding its guidance and controller), ``per-node`` (every node its own process,
as ChoiRbot's launch file does). This process runs a monitor node, which also publishes
the team's markers while somebody subscribes, and (``--foxglove``) a Foxglove server;
``--gui`` starts pybullet's window as a process of its own (docs/watching.md). Every run gets its
own DDS domain unless ``ROS_DOMAIN_ID`` is set. ``--rehearsal`` runs a scenario as a
deployment on real TurtleBot3s would run (:func:`rehearse`, docs/real-robots.md).
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import resource
import signal
import sys
import time
from datetime import datetime
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

from choirbot.cli import ROS_ENV_FILE
from choirbot.core.metrics import ConvergenceWatch, at_rest_since, held_since, min_pairwise_distance, summarize
from choirbot.core.robots import NOMINAL_SUFFIX, WATCHDOG_TIMEOUT_S, WATCHED_SUFFIX
from choirbot.core.scenario import (
    LARGE_TEAM,
    SIMULATOR_MODES,
    Scenario,
    default_safety,
    load_scenario,
    save_scenario,
    team_scenario,
)
from choirbot.core.view import team_view
from choirbot.errors import ChoirbotError
from choirbot.ros.node import PARAMETER_SERVICES_VARIABLE
from choirbot.ros.pose import TEAM_STATE_TOPIC
from choirbot.ros.spin import KILL_NODES_SIGNAL
from choirbot.runner.isolation import claim_domain, isolated_env
from choirbot.runner.laws import Law, resolve_law
from choirbot.runner.parameters import node_parameters
from choirbot.runner.processes import Child, ProcessGroup
from choirbot.runner.report import RunData, plot_run, write_metrics, write_trajectories
from choirbot.runner.rosparams import write_params_file
from choirbot.viz.markers import MARKERS_TOPIC, METRIC_TOPIC, VIEW_FRAME, MarkerPublisher

if TYPE_CHECKING:
    from choirbot.viz.foxglove_server import FoxgloveView  # foxglove-sdk: imported only for --foxglove

#: The seed's flagship: what ``run_formation.py`` runs unless told otherwise.
FLAGSHIP = Path(str(resources.files("choirbot_examples") / "scenarios" / "hexagon.yaml"))
LAYOUTS = ("single", "per-agent", "per-node")
AGENT = "choirbot.runner.agents"
RECORDER_SETTLE_SEC = 1.0
VIEW_RATE_HZ = 10.0  # views (markers, Foxglove, the window) per sim second
FOXGLOVE_PORT = 8765  # Foxglove's own default
STALL_SEC = 15.0  # wall seconds without a new sample before the run is declared stuck
FAULT_TIMEOUT_SEC = 10.0  # wall seconds for an injected fault to take effect


class RunError(ChoirbotError):
    """Raised when a run cannot go on: a child died, or the graph never came up."""


class Interrupted(ChoirbotError):
    """Raised at the next safe point after SIGINT or SIGTERM."""


#: Set by the signal handler; checked by every loop of the run. Raising from the
#: handler itself could land inside rclpy's C++ code and come out as another error.
STOP_SIGNAL: list[str] = []


#: On a terminal, progress is one line redrawn in place; in a log, a line a second.
LIVE = sys.stdout.isatty()


def progress(t: float, duration: float, metric: str, min_distance: float, rtf: float) -> None:
    """``metric``: the law's convergence metric, as words and value (or nothing)."""
    status = f"t = {t:6.1f} s   {metric}min distance {min_distance:5.2f} m   real-time factor {rtf:4.2f}"
    if not LIVE:
        print(f"  {status}", flush=True)
        return
    done = min(int(20 * t / duration), 20)
    print(f"\r[{'#' * done}{'.' * (20 - done)}] {status}", end="", flush=True)


def parse_args(argv: list[str] | None, flagship: bool = False) -> argparse.Namespace:
    """The options of a run. ``flagship``: ``run_formation.py``'s, where the scenario is
    an option (the seed's hexagon by default) or a generated team (``--robots N``);
    otherwise (``choirbot run``) the scenario file comes first."""
    prog = "run_formation.py" if flagship else "choirbot run"
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n\n")[0])
    if flagship:
        team = parser.add_mutually_exclusive_group()
        team.add_argument("--scenario", type=Path, default=FLAGSHIP, help="scenario file (default: the seed)")
        team.add_argument(
            "--robots", type=int, metavar="N", help="a generated team of N robots (grid target, rigid graph) instead"
        )
    else:
        parser.add_argument("scenario", type=Path, help="scenario file (YAML)")
    parser.add_argument("--layout", choices=LAYOUTS, default="single", help="how nodes map onto processes")
    parser.add_argument("--L", type=float, help="hexagon side (m) of a hexagon target; the seed's is 3.0")
    parser.add_argument("--seed", type=int, help="seed of the start perturbation; the seed's is 1")
    parser.add_argument("--tol", type=float, help="convergence tolerance of the law's metric (m); scenario's or law's")
    parser.add_argument("--hold", type=float, help="sim seconds the metric must stay under --tol (scenario's or law's)")
    parser.add_argument("--duration", type=float, help="give up after this many sim seconds (scenario's)")
    parser.add_argument("--rate", type=float, metavar="HZ", help="guidance rate (scenario's)")
    parser.add_argument("--mode", choices=SIMULATOR_MODES, help="simulator world (scenario's); see the robot models")
    parser.add_argument(
        "--safety",
        choices=("on", "off"),
        help="each robot's safety filter: on (the scenario's, or the defaults) or off (scenario's: its 'safety')",
    )
    parser.add_argument(
        "--rtf",
        type=real_time_factor,
        metavar="max|X",
        help="pace: 'max' (default; 1 with --gui) steps as fast as the slowest node allows; "
        "X caps it at X sim s per wall s",
    )
    parser.add_argument("--out", type=Path, default=None, help="results folder (default results/<scenario>-<time>)")
    parser.add_argument("--startup-timeout", type=float, default=60.0, help="wall seconds allowed for start-up")
    parser.add_argument(
        "--external-agents",
        action="store_true",
        help="start no agent: wait for agents started elsewhere (choirbot_agent --scenario F --id I)",
    )
    parser.add_argument("--record", type=Path, metavar="FILE.mcap", help="record every agent topic and /clock")
    parser.add_argument("--keep-going", action="store_true", help="report a crashed agent and go on with the rest")
    parser.add_argument(
        "--rehearsal",
        action="store_true",
        help="as a real deployment: real-time simulator of real TurtleBot3s, agents on timers in their own "
        "processes, motion capture as their pose source, a watchdog on every robot",
    )
    views = parser.add_argument_group("watching the run (docs/watching.md)")
    views.add_argument("--gui", action="store_true", help="the pybullet window, in real time unless --rtf says")
    views.add_argument(
        "--foxglove",
        type=int,
        nargs="?",
        const=FOXGLOVE_PORT,
        metavar="PORT",
        help=f"a live Foxglove WebSocket server on localhost (default port {FOXGLOVE_PORT})",
    )
    faults = parser.add_argument_group("fault injection")
    faults.add_argument(
        "--kill-agent",
        type=int,
        metavar="ID",
        help="kill this agent during the run: SIGKILL its processes, or (layout single) destroy its nodes",
    )
    faults.add_argument("--at", type=float, default=5.0, metavar="T", help="... at T s of sim time (default 5)")
    args = parser.parse_args(argv)
    args.flagship = flagship
    if args.gui and not os.environ.get("DISPLAY"):
        parser.error("--gui opens a window, but DISPLAY is not set: run it on a desktop, or under a virtual "
                     "X server (xvfb-run -a ...; docs/watching.md)")  # fmt: skip
    if args.rtf is None:
        args.rtf = 1.0 if args.gui else 0.0  # a window shows the run as it would go on robots
    if args.foxglove is not None and not 0 <= args.foxglove < 65536:
        parser.error(f"--foxglove PORT must be a port number (0: any free one), got {args.foxglove}")
    if args.rehearsal and args.layout == "single":
        args.layout = "per-agent"  # agents in their own processes, as on their own machines
    if args.kill_agent is not None and args.external_agents:
        parser.error("--kill-agent needs agents this run starts, not --external-agents")
    for name in ("tol", "hold", "duration", "rate", "startup_timeout"):
        if getattr(args, name) is not None and not getattr(args, name) > 0:
            parser.error(f"--{name.replace('_', '-')} must be positive, got {getattr(args, name)}")
    return args


def real_time_factor(text: str) -> float:
    """``--rtf``: 'max' is 0 (no cap), as the simulator's ``real_time_factor`` takes it."""
    if text == "max":
        return 0.0
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be 'max' or a positive number, got {text!r}") from None
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"must be 'max' or a positive number, got {text!r}")
    return value


def module_argv(module: str, *ros_args: str) -> list[str]:
    return [sys.executable, "-m", module, "--ros-args", *ros_args]


class Run:
    """One orchestrated run: its processes, its monitor node, its results folder."""

    def __init__(self, args: argparse.Namespace, scenario: Scenario, law: Law, folder: Path) -> None:
        import rclpy
        from rclpy.signals import SignalHandlerOptions

        from choirbot.ros.executor import LeanExecutor
        from choirbot.runner.monitor import TeamMonitor

        self.args, self.scenario, self.law, self.folder = args, scenario, law, folder
        # the fault's step (see inject_fault); a rehearsal runs on, as the world does
        pause_at = args.at if args.kill_agent is not None and not args.rehearsal else None
        params = node_parameters(
            scenario, law, args.rtf, latched=args.record is not None, pause_at_sec=pause_at, deployment=args.rehearsal
        )
        self.clock_hz = params["/simulator"]["clock_rate_hz"]
        if args.gui:
            params["/viewer"] = {"robot": scenario.robot}
        self.params_file = write_params_file(folder / "params.yaml", params)
        self.scenario_file = save_scenario(scenario, folder / "scenario.yaml")
        self.procs = ProcessGroup(folder / "logs", self.child_env())
        self.context = rclpy.Context()
        # Signals are this script's to handle (see main): it must stop its children first.
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.monitor = TeamMonitor(
            scenario.namespaces,
            record_inputs=scenario.model.input if args.kill_agent is not None else None,
            holonomic=not scenario.model.unicycle,
            step_period_s=None if args.rehearsal else 1.0 / scenario.rate_hz,
            mocap=args.rehearsal,
            context=self.context,
        )
        self.executor = LeanExecutor(context=self.context)
        self.executor.add_node(self.monitor)
        self.markers = MarkerPublisher(self.monitor, VIEW_FRAME, latched=args.record is not None)
        self.foxglove: FoxgloveView | None = None  # the live server (--foxglove), from start()
        self.viewer: Child | None = None  # the pybullet window's process
        self._last_view = -1  # the tenth of a sim second (VIEW_RATE_HZ) of the latest view
        self.sim: Child | None = None  # the process hosting the simulator
        self.recorder: Child | None = None
        self.agents: dict[int, list[Child]] = {}  # the processes hosting each agent's nodes
        self.crashes: list[str] = []  # what --keep-going let through
        self.killed_at: float | None = None  # sim time of the injected fault
        self.end_sample: int | None = None  # the monitor's sample that ended the run
        self.unpaused_at = 0.0  # wall (monotonic) time sim time started
        self.stepped = (0.0, 0.0)  # sim time and wall time from the unpause to the end sample
        self._next_poll = 0.0

    def child_env(self) -> dict[str, str]:
        """The processes' environment: this one's, and for a team of more than
        ``LARGE_TEAM`` robots, nodes without parameter services (unless the user says
        otherwise): their endpoints doubled a 100-robot team's start-up (docs/speed.md)."""
        env = dict(os.environ)
        if self.scenario.n > LARGE_TEAM and PARAMETER_SERVICES_VARIABLE not in env:
            env[PARAMETER_SERVICES_VARIABLE] = "0"
            print(f"{self.scenario.n} robots: the nodes start without parameter services, for a faster start-up "
                  f"({PARAMETER_SERVICES_VARIABLE}=1 keeps them)")  # fmt: skip
        return env

    def close(self) -> None:
        self.pause_physics()  # robots stand still, and nothing publishes, while the nodes go down
        # Together: each waits (bounded) for its subscribers' acknowledgements, and a
        # killed agent's subscriptions never acknowledge (choirbot.ros.spin.deliver_published).
        self.procs.stop([c for children in self.agents.values() for c in children] + ([self.sim] if self.sim else []))
        if self.recorder is not None:  # the team's markers and metric, in the bag too
            from choirbot.ros.spin import deliver_published

            deliver_published([self.monitor], timeout_sec=5.0, give_up=lambda: self.recorder.returncode is not None)
        self.procs.stop_all()  # the recorder last: it closes its file
        if self.foxglove is not None:
            self.foxglove.close()
        self.executor.shutdown(timeout_sec=0)
        self.monitor.destroy_node()
        self.context.try_shutdown()

    def pause_physics(self) -> None:
        """Best effort, bounded: the simulator may already be gone."""
        from std_srvs.srv import Empty

        if self.sim is None or self.sim.returncode is not None:
            return
        client = self.monitor.create_client(Empty, "/pause_physics")
        future = client.call_async(Empty.Request()) if client.wait_for_service(timeout_sec=1.0) else None
        deadline = time.monotonic() + 2.0
        while future is not None and not future.done() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)

    def check(self) -> None:
        """Raise if the user asked to stop or a child process failed."""
        if STOP_SIGNAL:
            raise Interrupted(STOP_SIGNAL[0])
        if time.monotonic() < self._next_poll:
            return
        self._next_poll = time.monotonic() + 0.2  # polling children costs: a fast run spins often
        if self.viewer is not None and self.viewer.returncode is not None:
            self.viewer_ended()
        must_run = [c for children in self.agents.values() for c in children]
        must_run += [c for c in (self.sim, self.recorder) if c is not None]
        for child in self.procs.failed(must_run=must_run):
            if child.name in self.crashes or self.killed(child):
                continue
            report = f"{child.name} exited with code {child.returncode}:\n{child.log_tail()}"
            if child is self.sim or not self.args.keep_going:
                raise RunError(report)
            self.crashes.append(child.name)
            print(f"warning (--keep-going): {report}", file=sys.stderr)

    def viewer_ended(self) -> None:
        """The window's process ended: closed by its user (as Ctrl-C), or never open, or crashed."""
        from choirbot.viz.gui import WINDOW_OPEN

        log = self.viewer.log_path.read_text(errors="replace")
        if WINDOW_OPEN not in log:
            raise RunError(f"the pybullet window did not open:\n{self.viewer.log_tail()}")
        if "Traceback (most recent call last)" in log:
            raise RunError(f"the pybullet window's process failed:\n{self.viewer.log_tail(10)}")
        raise Interrupted("the pybullet window was closed")

    def killed(self, child: Child) -> bool:
        return self.killed_at is not None and child in self.agents.get(self.args.kill_agent, [])

    def inject_fault(self) -> None:
        """Kill the ``--kill-agent`` agent at ``--at``: SIGKILL its processes, or, sharing
        the team's process (``single``), have that process destroy its nodes. Either way
        its topics go silent. The simulator pauses at ``--at`` (``pause_at_sec``) and this
        waits until the team state of that step is in: the fault lands on that
        step however far behind this process runs. Then physics goes on."""
        t = min(self.monitor.latest_stamp_ns) * 1e-9
        if self.args.kill_agent is None or self.killed_at is not None or t < self.args.at - 1e-9:
            return
        ns = self.scenario.namespaces[self.args.kill_agent]
        victims = self.agents.get(self.args.kill_agent)
        if victims is None:  # single: its nodes live in the team's process
            os.kill(self.sim.process.pid, KILL_NODES_SIGNAL)
            how = f"destroyed {ns}'s nodes in the {self.sim.name} process ({KILL_NODES_SIGNAL.name})"
            gone = lambda: f"/{ns}" not in {space for _, space in self.monitor.get_node_names_and_namespaces()}  # noqa: E731
        else:
            for victim in victims:
                if victim.returncode is None:  # it may have crashed already (--keep-going)
                    os.killpg(victim.process.pid, signal.SIGKILL)
            how = f"killed {', '.join(v.name for v in victims)} (SIGKILL)"
            gone = lambda: all(v.returncode is not None for v in victims)  # noqa: E731
        deadline = time.monotonic() + FAULT_TIMEOUT_SEC
        self.spin_until(gone, deadline, f"{ns} to be gone", f"the fault took longer than {FAULT_TIMEOUT_SEC:g} s")
        self.killed_at = t
        self.unpause(deadline)
        print(f"fault injected: {how} at t = {t:.2f} s", flush=True)

    def fault_report(self) -> dict:
        """Who held after the injected fault, who kept going, and whether the orphan robot
        stopped. A robot driven by accelerations brakes when it holds: its neighbours'
        final speeds are reported instead of when their inputs went to zero."""
        victim, t0 = self.args.kill_agent, self.monitor.recording.times[0]
        report: dict = {"killed": self.scenario.namespaces[victim], "at_s": round(self.killed_at - t0, 3)}
        report["neighbors"], report["others"] = {}, {}
        final = self.monitor.recording.states[-1]
        for i, ns in enumerate(self.scenario.namespaces):
            if i == victim:
                continue
            log = self.monitor.inputs[i]
            if victim in self.scenario.neighbors(i)[0] and self.scenario.model.input == "acceleration":
                report["neighbors"][ns] = {"final_speed_mps": float(abs(final[i, 3]))}
            elif victim in self.scenario.neighbors(i)[0]:  # i hears the victim: it must hold
                since = held_since(log, self.killed_at)
                report["neighbors"][ns] = {
                    "held": since is not None,
                    "held_after_s": None if since is None else round(since - self.killed_at, 3),
                }
            else:
                report["others"][ns] = {"kept_going": any(u > 0 for t, u in log if t > self.killed_at)}
        report["killed_robot_final_speed_mps"] = float(abs(final[victim, 3]))
        times, states = self.monitor.recording.arrays()
        rest = at_rest_since(times, states[:, victim, :2], self.killed_at)
        report["killed_robot_at_rest_after_s"] = None if rest is None else round(rest - self.killed_at, 3)
        return report

    def rehearsal_report(self) -> dict:
        """How a rehearsal was judged, and what each robot's watchdog did."""
        from choirbot.safety import WATCHDOG_PREFIX

        return {
            "judged_from": self.monitor.pose_topic("<ns>"),
            "guidance_rate_hz": self.scenario.rate_hz,
            "watchdogs": self.logged_counts(WATCHDOG_PREFIX),
        }

    def spin_until(self, done, deadline: float, what: str, bound: str | None = None) -> None:
        """Spin until ``done()``; raise once the monotonic clock passes ``deadline``
        (``bound`` says what set it: by default the start-up timeout)."""
        while not done():
            self.check()
            if time.monotonic() > deadline:
                bound = bound or f"start-up took longer than --startup-timeout {self.args.startup_timeout:g} s"
                raise RunError(f"{bound}: still waiting for {what}")
            self.executor.spin_once(timeout_sec=0.05)

    def unpause(self, deadline: float) -> None:
        from std_srvs.srv import Empty

        client = self.monitor.create_client(Empty, "/unpause_physics")
        self.spin_until(client.service_is_ready, deadline, "/unpause_physics")
        future = client.call_async(Empty.Request())
        self.spin_until(future.done, deadline, "the simulator to unpause")
        self.monitor.destroy_client(client)

    def start(self) -> float:
        """Bring the whole system up; return the wall time it took."""
        t0 = time.monotonic()
        timeout = t0 + self.args.startup_timeout  # one deadline for the whole start-up
        if self.args.foxglove is not None:
            self.start_foxglove()
        self.start_simulator()
        if self.args.gui:
            self.viewer = self.procs.start(
                "viewer", module_argv("choirbot.viz.gui", "--params-file", str(self.params_file))
            )
        if self.args.record:
            argv = [sys.executable, "-m", "choirbot.cli", "bag", "record", "-o", str(self.args.record), *self.recorded]
            self.recorder = self.procs.start("recorder", argv)
        self.check()
        self.start_agents()
        self.spin_until(self.graph_complete, timeout, "every agent's nodes and topics")
        if self.recorder is not None:
            # Discovery is pairwise: this process seeing the recorder's subscriptions does
            # not mean every publisher does yet, and a volatile writer owes nothing to a
            # reader it has not matched. The recorder says when it has matched every
            # publisher; the publishers' side follows, given time to settle.
            from choirbot.cli.bag import MATCHED_LINE

            log = self.recorder.log_path
            self.spin_until(lambda: MATCHED_LINE in log.read_text(errors="replace"), timeout, "the recorder")
            settle = time.monotonic() + RECORDER_SETTLE_SEC
            self.spin_until(lambda: time.monotonic() > settle, timeout, "discovery to settle")
        self.unpause(timeout)
        self.unpaused_at = time.monotonic()
        return self.unpaused_at - t0

    def start_foxglove(self) -> None:
        from choirbot.viz.foxglove_server import FoxgloveView

        # a client gone without a goodbye would log a line per message still queued to it
        logging.getLogger("foxglove").setLevel(logging.CRITICAL)
        try:
            self.foxglove = FoxgloveView(
                self.scenario.namespaces,
                port=self.args.foxglove,
                frame=VIEW_FRAME,
                radius=self.scenario.model.footprint_radius,
            )
        except RuntimeError as exc:  # the port is taken
            raise RunError(f"--foxglove {self.args.foxglove}: {exc} (0 picks a free port)") from None
        print(f"Foxglove: open {self.foxglove.url} in the Foxglove app (layout: docs/foxglove-layout.json)")

    def start_simulator(self) -> None:
        """The simulator's process: its own, or (``single``) the one hosting every node."""
        params = ("--params-file", str(self.params_file))
        ids = [arg for i in range(self.scenario.n) for arg in ("--id", str(i))]
        if self.scenario.watchdog_s is not None and self.args.layout != "single":
            # the robots' watchdogs run with the robots, not with their agents
            self.sim = self.procs.start("robots", self.agent_argv(*ids, "--with-simulator", "--node", "watchdog"))
            return
        if self.args.layout != "single" or self.args.external_agents:
            self.sim = self.procs.start("simulator", module_argv("sim_bridge.simulator", *params))
            return
        if self.args.kill_agent is not None:
            ids += ["--doomed-agent", str(self.args.kill_agent)]
        self.sim = self.procs.start("team", self.agent_argv(*ids, "--with-simulator"))

    def agent_argv(self, *options: str) -> list[str]:
        """The agent host (:mod:`choirbot.runner.agents`) on this run's scenario and parameters."""
        host = [sys.executable, "-m", AGENT, "--scenario", str(self.scenario_file), *options]
        if self.args.rehearsal:
            host.append("--deployment")
        return [*host, "--ros-args", "--params-file", str(self.params_file)]

    def start_agents(self) -> None:
        """Each agent's processes, by layout (``single``: already running with the simulator)."""
        if self.args.external_agents:
            print(f"waiting for the {self.scenario.n} agents to be started elsewhere", flush=True)
            return
        nodes = ["guidance"] + (["controller"] if self.law.controller is not None else [])
        nodes += ["safety"] if self.scenario.safety is not None else []
        for i, ns in enumerate(self.scenario.namespaces):
            if self.args.layout == "per-agent":
                self.agents[i] = [self.procs.start(ns, self.agent_argv("--id", str(i)))]
            elif self.args.layout == "per-node":
                self.agents[i] = [
                    self.procs.start(f"{ns}_{node}", self.agent_argv("--id", str(i), "--node", node)) for node in nodes
                ]

    @property
    def agent_topics(self) -> tuple[str, ...]:
        """Each agent's topics: its odometry, its guidance's input, its robot's command
        (and with a safety filter, the nominal command and the sensed robots)."""
        model = self.scenario.model
        topics = ["odom", model.input, *([model.command_topic] if model.needs_controller else []), "communicator"]
        if self.scenario.safety is not None:
            topics += [model.command_topic + NOMINAL_SUFFIX, "sensed_robots"]
        return tuple(topics)

    @property
    def recorded(self) -> list[str]:
        """Topics ``--record`` writes: /clock, every agent's topics, and the team's view
        (markers and metric, for Foxglove: docs/watching.md)."""
        agents = [f"/{ns}/{name}" for ns in self.scenario.namespaces for name in self.agent_topics]
        return ["/clock", *agents, MARKERS_TOPIC, METRIC_TOPIC]

    def recording_report(self) -> dict:
        """Per recorded topic: messages in the bag against messages its publishers sent."""
        from choirbot.cli.bag import bag_summary
        from choirbot.ros.spin import PUBLISHED_PREFIX

        published = {**self.logged_counts(PUBLISHED_PREFIX), **self.markers.published}
        in_bag = bag_summary(self.args.record)["topics"]
        topics = {
            t: {"recorded": in_bag.get(t, {}).get("count", 0), "published": published.get(t)} for t in self.recorded
        }
        lost = sum(max(0, (r["published"] or 0) - r["recorded"]) for r in topics.values())
        return {"file": str(self.args.record), "topics": topics, "lost": lost}

    def logged_counts(self, prefix: str) -> dict[str, int]:
        """What every process logged at shutdown under ``prefix`` (see :func:`choirbot.ros.spin.log_counts`)."""
        from choirbot.ros.spin import read_counts

        counts: dict[str, int] = {}
        for child in self.procs.children:
            counts.update(read_counts(child.log_path.read_text(errors="replace"), prefix))
        return counts

    def performance(self) -> dict:
        """Speed of the run, from the end sample and what each process logged at shutdown
        (call after :meth:`close`): the real-time factor, the achieved guidance rate,
        messages per wall second, the CPU of every process, late robots (lockstep)."""
        from choirbot.ros.spin import PUBLISHED_PREFIX
        from sim_bridge.simulator import LATE_PREFIX

        sim_s, wall_s = self.stepped
        published, late = self.logged_counts(PUBLISHED_PREFIX), self.logged_counts(LATE_PREFIX)
        stepped_s = (published.get("/clock", 1) - 1) / self.clock_hz  # the simulator's steps
        inputs = [published.get(f"/{ns}/{self.scenario.model.input}", 0) for ns in self.scenario.namespaces]
        children = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu_s = children.ru_utime + children.ru_stime + time.process_time()
        return {
            "sim_time_s": round(sim_s, 3),
            "stepping_wall_time_s": round(wall_s, 3),
            "real_time_factor": round(sim_s / wall_s, 3) if wall_s > 0 else None,
            "guidance_rate_hz": round(sum(inputs) / len(inputs) / stepped_s, 2) if stepped_s > 0 else None,
            "messages_published": sum(published.values()),
            "messages_per_wall_s": round(sum(published.values()) / wall_s, 1) if wall_s > 0 else None,
            "cpu_s": round(cpu_s, 2),
            "late_steps": late,
        }

    @property
    def process_count(self) -> int:
        """Long-lived processes of the run, this one included."""
        return 1 + (self.sim is not None) + sum(len(children) for children in self.agents.values())

    def graph_complete(self) -> bool:
        """Every agent's topics have the publishers and subscribers the run needs."""
        m, model = self.monitor, self.scenario.model
        controller = int(self.law.controller is not None)
        watched = model.command_topic + WATCHED_SUFFIX
        for i, ns in enumerate(self.scenario.namespaces):
            _, out_neigh = self.scenario.neighbors(i)
            # the guidance, (the controller,) and in a rehearsal this monitor
            pose_topic = self.monitor.pose_topic(ns) if self.args.rehearsal else f"/{ns}/odom"
            if (
                m.count_publishers(f"/{ns}/odom") < 1  # the robot, spawned with the world
                or m.count_subscribers(pose_topic) < 1 + controller + self.args.rehearsal
                or m.count_publishers(f"/{ns}/{model.input}") < 1
                # the controller or the robot itself (and this monitor)
                or m.count_subscribers(f"/{ns}/{model.input}") < 1 + bool(m.records_inputs)
                or (controller and m.count_publishers(f"/{ns}/{model.command_topic}") < 1)
                or (controller and m.count_subscribers(f"/{ns}/{model.command_topic}") < 1)
                or m.count_subscribers(f"/{ns}/communicator") < len(out_neigh)
                or (self.scenario.safety is not None and not self.safety_complete(ns))
                or (self.scenario.watchdog_s is not None and not self.linked(f"/{ns}/{watched}"))
            ):
                return False
        if not self.args.rehearsal and m.count_publishers(TEAM_STATE_TOPIC) < 1:
            return False  # what this monitor records
        if self.viewer is not None and not self.heard_by(MARKERS_TOPIC, "viewer"):
            return False  # its window opens first: the run starts in view
        if self.recorder is not None:  # nothing may be published before the recorder listens
            return all(self.heard_by(topic, "bag_recorder") for topic in self.recorded)
        return True

    def heard_by(self, topic: str, node_name: str) -> bool:
        """Whether node ``node_name`` subscribes to ``topic``."""
        return any(i.node_name == node_name for i in self.monitor.get_subscriptions_info_by_topic(topic))

    def safety_complete(self, ns: str) -> bool:
        """An agent's safety filter hears its nominal command and its sensor."""
        return self.linked(f"/{ns}/{self.scenario.model.command_topic}{NOMINAL_SUFFIX}", f"/{ns}/sensed_robots")

    def linked(self, *topics: str) -> bool:
        """Each topic has a publisher and a subscriber."""
        m = self.monitor
        return all(m.count_publishers(t) >= 1 and m.count_subscribers(t) >= 1 for t in topics)

    def safety_report(self, closest: float) -> dict:
        """The run's safety: how close robots came between their footprints (``closest``:
        centre to centre, as ``summarize`` found it), the simulator's contacts, and what
        each safety filter did."""
        from choirbot.safety import SAFETY_PREFIX
        from sim_bridge.simulator import CONTACTS_PREFIX

        report: dict = {
            "min_footprint_gap_m": round(closest - 2 * self.scenario.model.footprint_radius, 4),
            "contacts": self.logged_counts(CONTACTS_PREFIX),
        }
        safety = self.scenario.safety
        if safety is not None:
            filters = self.logged_counts(SAFETY_PREFIX)
            report["filter"] = {**vars(safety), "agents": filters}
            for key in ("changed", "braked", "deadlocks"):
                report["filter"][key] = sum(f[key] for f in filters.values())
            report["filter"]["active_s_max"] = max((f["active_s"] for f in filters.values()), default=0.0)
        return report

    def watch(self) -> tuple[bool, str]:
        """Spin until convergence or the end of the run; return (whether the run achieved
        what it had to, why it ended): converged by the law's metric, or, for a law that
        names none, ran its whole duration.

        The run ends at the sample that decides it, whatever came in after it: in
        lockstep, the same scenario ends at the same sim time with the same positions.
        """
        watch = ConvergenceWatch(self.args.tol, self.args.hold)
        recording, convergence = self.monitor.recording, self.law.convergence
        next_print = last_sample = time.monotonic()
        while True:
            self.check()
            self.executor.spin_once(timeout_sec=0.05)
            new, self.monitor.new_samples = self.monitor.new_samples, 0
            if new:
                last_sample = time.monotonic()
            elif last_sample + STALL_SEC < time.monotonic():
                raise RunError(
                    f"sim time has not advanced for {STALL_SEC:g} s of wall time (simulator paused or stuck?)"
                )
            if not recording.times:
                continue
            for k in range(len(recording.times) - new, len(recording.times)):
                t = recording.times[k]  # t = 0 at unpause
                self.end_sample, self.stepped = k, (t, time.monotonic() - self.unpaused_at)
                self.show(t, recording.states[k])
                fault_pending = self.args.kill_agent is not None and self.killed_at is None
                if convergence is not None and not fault_pending:
                    error = convergence.metric(recording.states[k][:, :2], self.scenario)
                    if watch.update(t, error):
                        return True, (f"converged: {convergence.name} under {self.args.tol:g} m "
                                      f"for {self.args.hold:g} s")  # fmt: skip
                if t >= self.args.duration:
                    if convergence is None:
                        return True, f"ran the whole --duration {self.args.duration:g} s of sim time"
                    return False, f"not converged within --duration {self.args.duration:g} s of sim time"
            t = recording.times[-1]
            positions = recording.states[-1][:, :2]
            self.inject_fault()
            if time.monotonic() >= next_print:
                next_print += 1.0 if not LIVE else 0.2
                metric = "" if convergence is None else (
                    f"{convergence.name} {convergence.metric(positions, self.scenario):7.4f} m   "
                )  # fmt: skip
                rtf = t / max(self.stepped[1], 1e-9)
                progress(t, self.args.duration, metric, min_pairwise_distance(positions), rtf)

    def show(self, t: float, states) -> None:
        """A sample to every view that wants it, the first of each :data:`VIEW_RATE_HZ` period of sim time."""
        start = self.monitor.recording.times[0]
        period = math.floor((t - start) * VIEW_RATE_HZ + 1e-6)  # counted, not summed: no drift
        if period <= self._last_view or not (self.markers.wanted or (self.foxglove and self.foxglove.watched)):
            return
        self._last_view = period
        view = team_view(t, states, self.scenario, self.law.convergence, self.args.tol, start)
        self.markers.publish(view)
        if self.foxglove is not None:
            self.foxglove.publish(view)

    def results(self, metrics_extra: dict) -> dict:
        if not self.monitor.recording.times:
            metrics: dict = {"samples": 0}
        else:
            times, states = self.monitor.recording.arrays()
            if self.end_sample is not None:  # what the simulator did after the run's end is not the run's
                times, states = times[: self.end_sample + 1], states[: self.end_sample + 1]
            sc, args, convergence = self.scenario, self.args, self.law.convergence
            metrics = summarize(times, states[:, :, :2], sc, convergence, args.tol, args.hold)
            metrics["safety"] = self.safety_report(metrics["min_pairwise_distance_m"])
            write_trajectories(self.folder, times, states, sc.namespaces)
            try:
                plot_run(self.folder, RunData(times, states, sc, convergence, args.tol), video_alongside=True)
            except ChoirbotError as exc:  # a video encoder that fails must not cost the run its metrics
                print(f"warning: {exc}", file=sys.stderr)
                metrics["plot_error"] = str(exc)
        metrics.update(metrics_extra)
        metrics["performance"] = self.performance()
        if self.crashes:
            metrics["crashed"] = self.crashes
        if self.args.rehearsal:
            metrics["rehearsal"] = self.rehearsal_report()
        if self.killed_at is not None:
            metrics["fault"] = self.fault_report()
        if self.recorder is not None and self.args.record.exists():
            metrics["recording"] = self.recording_report()
        write_metrics(self.folder, metrics)
        return metrics


def request_stop(signum: int, _frame) -> None:
    """SIGINT and SIGTERM both end the run the same orderly way."""
    STOP_SIGNAL.append(signal.Signals(signum).name)


#: A rehearsal's guidance rate unless ``--rate`` says otherwise: a real TurtleBot3's
#: odometry comes at about 20 Hz, and its commands go out over Wi-Fi.
REHEARSAL_RATE_HZ = 20.0


def rehearse(scenario: Scenario, args: argparse.Namespace) -> None:
    """What a real deployment of ``scenario`` changes: TurtleBot3s take TwistStamped,
    agents take their poses from motion capture, every robot (that a zero command
    stops) has a watchdog, and the guidance runs at :data:`REHEARSAL_RATE_HZ`."""
    model = scenario.model
    scenario.enable_stamped_cmd_vel = scenario.enable_stamped_cmd_vel or model.unicycle
    scenario.pose_source = "mocap"
    if scenario.watchdog_s is None and model.input != "acceleration":
        scenario.watchdog_s = WATCHDOG_TIMEOUT_S
    if args.rate is None:
        scenario.guidance.rate_hz = REHEARSAL_RATE_HZ


def resolve(args: argparse.Namespace) -> tuple[Scenario, Law]:
    """The scenario, with the command line's overrides, and its law; fills in the
    options they decide (tolerance, hold and duration).

    :raises ChoirbotError: for a scenario, law or option that does not fit.
    """
    if getattr(args, "robots", None) is not None:
        if args.L is not None:
            raise ChoirbotError("--L is the hexagon's side: it does not apply to --robots")
        scenario = team_scenario(args.robots, seed=1 if args.seed is None else args.seed)
    else:
        scenario = load_scenario(args.scenario, side=args.L, seed=args.seed)
    if args.rate is not None:
        scenario.guidance.rate_hz = args.rate
    if args.mode is not None:
        scenario.simulator_mode = args.mode
    if args.rehearsal:
        rehearse(scenario, args)
    if args.safety == "off":
        scenario.safety = None
    elif args.safety == "on" and scenario.safety is None:
        scenario.safety = default_safety(scenario.model)
    where = "" if getattr(args, "robots", None) is not None else f"{args.scenario}: "
    try:
        scenario.validate()
        law = resolve_law(scenario)
    except ChoirbotError as exc:
        raise ChoirbotError(f"{where}{exc}") from None
    convergence = law.convergence
    for option, key in (("tol", "tolerance_m"), ("hold", "hold_s")):
        given = getattr(args, option) if getattr(args, option) is not None else getattr(scenario, key)
        if convergence is None and given is not None:
            raise ChoirbotError(
                f"{where}{key} (or --{option}) was given, but {scenario.guidance.cls} names no convergence metric"
            )
        value = None if convergence is None else (given if given is not None else getattr(convergence, key))
        setattr(args, option, value)
        setattr(scenario, key, value)
    if args.duration is None:
        args.duration = scenario.duration_s
    scenario.duration_s = args.duration
    if args.kill_agent is not None and not 0 <= args.kill_agent < scenario.n:
        raise ChoirbotError(f"--kill-agent must be an agent id in 0..{scenario.n - 1}, got {args.kill_agent}")
    if args.kill_agent is not None and not 0 <= args.at < args.duration:
        raise ChoirbotError(f"--at {args.at:g} must be within the run's duration (0 to {args.duration:g} s)")
    return scenario, law


def main(argv: list[str] | None = None, *, flagship: bool = False) -> int:
    """Run a scenario (see :func:`parse_args` for ``flagship``); return the exit code."""
    args = parse_args(argv, flagship)
    signal.signal(signal.SIGINT, request_stop)
    signal.signal(signal.SIGTERM, request_stop)
    signal.signal(signal.SIGHUP, request_stop)  # the terminal went away
    try:
        scenario, law = resolve(args)
    except ChoirbotError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    notes, facts = law.guidance.scenario_notes(scenario)
    for line in notes:
        print(line)
    prefix = "formation" if flagship else scenario.name
    folder = args.out or Path("results") / datetime.now().strftime(f"{prefix}-%Y%m%d-%H%M%S")
    folder.mkdir(parents=True, exist_ok=True)
    results = [folder / "metrics.json", folder / "trajectories.csv", *folder.glob("*.png"), *folder.glob("animation.*")]
    for old in results:
        old.unlink(missing_ok=True)  # a reused --out must not mix this run's results with an older one's
    domain = claim_domain()
    os.environ.update(isolated_env(domain.domain_id))
    ros_env = {
        k: os.environ[k]
        for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_STATIC_PEERS")
        if k in os.environ
    }
    (folder / ROS_ENV_FILE).write_text(json.dumps(ros_env) + "\n")  # for `choirbot --run FOLDER ...`
    law_name = scenario.guidance.cls.rsplit("/", 1)[-1]
    print(f"{prefix} run: {scenario.name} ({law_name}), N = {scenario.n} {scenario.robot}, layout {args.layout}; "
          f"results in {folder}")  # fmt: skip
    print(f"DDS: ROS_DOMAIN_ID={domain.domain_id}, discovery {os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE']}; "
          f"look inside with: choirbot --run {folder} topic list")  # fmt: skip
    wall_start = time.monotonic()
    run = Run(args, scenario, law, folder)
    extra: dict = {"complete": False, "scenario": scenario.name, "law": scenario.guidance.cls, "robot": scenario.robot}
    extra.update(layout=args.layout, **facts, ros_domain_id=domain.domain_id)
    achieved = False
    try:
        startup = run.start()
        extra.update(startup_wall_time_s=round(startup, 3), processes=run.process_count)
        print(f"all {scenario.n} agents up after {startup:.1f} s; running")
        achieved, why = run.watch()
        if LIVE:
            print()  # end the progress line
        extra.update(complete=True, end_reason=why)
        print(why)
    except Interrupted as exc:
        extra["end_reason"] = f"interrupted ({exc})"
        print(f"{extra['end_reason']}: stopping every process", file=sys.stderr)
    except RunError as exc:
        extra["end_reason"] = str(exc)
        print(f"error: {exc}", file=sys.stderr)
    finally:
        run.close()  # further signals only append to STOP_SIGNAL: the clean-up runs to its end
        extra["wall_time_s"] = round(time.monotonic() - wall_start, 3)
        metrics = run.results(extra)
        domain.release()
    if metrics.get("samples"):
        print(summary_line(metrics, law))
    if metrics.get("fault"):
        print(fault_line(metrics["fault"]))
    print(f"results: {folder}")
    judged = law.convergence is None or metrics.get("converged")
    return 0 if achieved and judged else 1


def summary_line(metrics: dict, law: Law) -> str:
    c = law.convergence
    parts = [] if c is None else [f"final {c.name} {metrics[f'final_{c.key}']:.4f} m"]
    parts.append(f"min distance {metrics['min_pairwise_distance_m']:.3f} m")
    safety = metrics["safety"]
    parts.append(f"contacts {safety['contacts'].get('steps', 0)} steps")
    if "filter" in safety:
        f = safety["filter"]
        parts.append(f"safety filter changed {f['changed']} commands ({f['deadlocks']} deadlocks)")
    if "final_shape_error_procrustes_m" in metrics:
        parts.append(f"shape error (Procrustes) {metrics['final_shape_error_procrustes_m']:.4f} m")
    parts.append(f"sim {metrics['sim_time_s']:.1f} s, wall {metrics['wall_time_s']:.1f} s")
    return ", ".join(parts)


def fault_line(fault: dict) -> str:
    def neighbour(ns: str, r: dict) -> str:
        if "final_speed_mps" in r:
            return f"{ns} braked to {r['final_speed_mps']:.3f} m/s"
        return f"{ns} after {r['held_after_s']} s" if r["held"] else f"{ns} DID NOT"

    held = ", ".join(neighbour(ns, r) for ns, r in fault["neighbors"].items())
    going = ", ".join(ns for ns, r in fault["others"].items() if r["kept_going"])
    rest = fault.get("killed_robot_at_rest_after_s")
    rest_text = "never at rest" if rest is None else f"at rest after {rest} s"
    return (
        f"fault report: {fault['killed']} killed at t = {fault['at_s']:.2f} s; its neighbours held: {held}; "
        f"kept going: {going or 'nobody'}; {fault['killed']}'s robot final speed "
        f"{fault['killed_robot_final_speed_mps']:.3f} m/s, {rest_text}"
    )


if __name__ == "__main__":
    sys.exit(main())

"""Every node's ROS parameters for a scenario, keyed by fully qualified name.

This is what the seed's launch file passes to each node; the runner writes it as
a standard ``--params-file``, and the agent host (``choirbot_agent --scenario``) uses
it directly. Runs are in lockstep: the simulator's clock ticks at the guidance rate,
and waits for every robot's command before each step. The agents' nodes then compute
from the stamps of their data, not from /clock: they do not subscribe to it
(``use_sim_time`` false), which saves a callback per node and step.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from choirbot.core.frames import MOCAP_TOPIC
from choirbot.core.graphs import diameter
from choirbot.core.naming import agent_namespace
from choirbot.core.parameters import law_parameters
from choirbot.core.pipeline import AgentPipeline
from choirbot.core.recording import SAMPLE_RATE_HZ
from choirbot.core.scenario import Scenario
from choirbot.runner.laws import Law

#: Wall seconds an agent waits for a neighbour's round once the neighbour has gone
#: (its process dead, its nodes destroyed) before it holds, and (longer) the simulator
#: for a gone robot's command before it counts the robot late; a neighbour or robot
#: that is alive, only slow, is waited for longer (docs/speed.md#lockstep). A lost
#: neighbour costs it once, not every round.
EXCHANGE_TIMEOUT_SEC = 1.0
LOCKSTEP_TIMEOUT_SEC = 2.0
#: On real robots (timers), how old a neighbour's data may be before an agent holds:
#: its robot moves at most 5 cm meanwhile.
DEPLOYMENT_EXCHANGE_TIMEOUT_SEC = 0.25


def node_parameters(
    scenario: Scenario,
    law: Law,
    real_time_factor: float = 0.0,
    *,
    latched: bool = False,
    pause_at_sec: float | None = None,
    deployment: bool = False,
) -> dict[str, dict]:
    """``law``: the scenario's resolved classes (:func:`choirbot.runner.laws.resolve_law`);
    ``real_time_factor``: the simulator's pace cap (0: as fast as the nodes go);
    ``latched``: the simulator's data topics transient-local too, as the team's links
    are (:data:`choirbot.ros.qos.TEAM_QOS`; for a recording, see
    :data:`choirbot.ros.qos.OVERRIDABLE`); ``pause_at_sec``: the simulator pauses once sim
    time reaches it (for fault injection); ``deployment``: the agents as on real robots
    (no lockstep: timers on wall time, each agent knowing where its robot's odometry
    started), and a simulator that rehearses such robots (:func:`rehearsal_simulator`)."""
    rate, model = scenario.rate_hz, scenario.model
    pipeline = agent_pipeline(scenario, law)  # each stage sends the next its commands signed; the last, the robot
    simulator: dict = {
        "paused": True,
        "lockstep": not deployment,
        "lockstep_timeout_sec": LOCKSTEP_TIMEOUT_SEC,
        "real_time_factor": float(real_time_factor),
        "clock_rate_hz": rate,
        "physics_rate_hz": _physics_rate(scenario, rate),
        "robot": scenario.robot,
        "mode": scenario.simulator_mode,
        # the team, spawned with the world
        "spawn_namespaces": scenario.robots,
        "spawn_poses": np.column_stack([scenario.initial_positions[:, :2], scenario.initial_yaws]).ravel().tolist(),
    }
    if scenario.watchdog_s is not None and not deployment:  # lockstep: who is alive is the agents' last nodes
        topic = pipeline.input_of("watchdog")
        simulator["lockstep_senders"] = [f"/{ns}/{topic}" for ns in scenario.namespaces]
    if deployment:
        simulator.update(rehearsal_simulator(scenario))
    else:  # the run's monitor samples the team state (a rehearsal is judged by motion capture)
        simulator["team_state_rate_hz"] = SAMPLE_RATE_HZ if rate % SAMPLE_RATE_HZ == 0 else rate
    simulator.update(model.simulator_parameters(scenario, simulator["clock_rate_hz"]))
    if pause_at_sec is not None:
        simulator["pause_at_sec"] = float(pause_at_sec)
    safety = scenario.safety
    if safety is not None:
        simulator["sensing_range_m"] = float(safety.sensing_radius_m)
    as_real = deployment and model.stampable  # a real TurtleBot3 takes TwistStamped
    stamped = {"enable_stamped_cmd_vel": True} if scenario.enable_stamped_cmd_vel or as_real else {}
    simulator.update(stamped)
    if latched:
        simulator["qos_overrides"] = _latched(f"/{robot}/odom" for robot in scenario.robots)
    params: dict[str, dict] = {"/simulator": simulator}
    if scenario.tasks is not None:
        t = scenario.tasks
        params["/task_table"] = {"N": scenario.n, "seed": t.seed, "bounds": list(t.bounds), "share": t.share}
        if t.positions is not None:
            mask = [int(i in robots) for robots in t.first_allowed(scenario.n) for i in range(scenario.n)]
            params["/task_table"].update(first_positions=[float(v) for p in t.positions for v in p], first_allowed=mask)
    solving = {"graph_diameter": diameter(scenario.adjacency)} if law.optimizes else {}  # an optimisation law's
    guidance_values = _law_values(law.guidance, scenario.guidance.parameters, scenario.n)
    if law.controller is not None:
        controller_values = _law_values(law.controller, scenario.controller.parameters, scenario.n)
    for i, ns in enumerate(scenario.namespaces):
        in_neigh, out_neigh = scenario.neighbors(i)
        pose = {"pose_source": scenario.pose_source}
        if scenario.pose_source == "mocap" and scenario.robots[i] != ns:  # tracked by the robot's name
            pose["mocap_topic"] = MOCAP_TOPIC.format(name=scenario.robots[i])
        if as_real:  # a real robot's odometry starts at zero where it stands
            pose["start_pose"] = [*map(float, scenario.initial_positions[i, :2]), float(scenario.initial_yaws[i])]
        timing = {"use_sim_time": False, "lockstep": not deployment, **pose}
        guidance = {
            **timing,
            "agent_id": i,
            "N": scenario.n,
            "in_neigh": in_neigh,
            "out_neigh": out_neigh,
            "update_frequency": rate,
            "exchange_timeout_sec": DEPLOYMENT_EXCHANGE_TIMEOUT_SEC if deployment else EXCHANGE_TIMEOUT_SEC,
            "input_topic": scenario.input,
            "dims": model.dims,
            **{name: values[i] for name, values in guidance_values.items()},
        }
        if scenario.edge_probability < 1:
            guidance.update(edge_probability=scenario.edge_probability, edge_seed=scenario.edge_seed,
                            edge_period_sec=scenario.edge_period_s)  # fmt: skip
        if scenario.leaders:
            guidance["is_leader"] = i in scenario.leaders
        guidance.update(solving)
        params[f"/{ns}/guidance"] = guidance
        if law.controller is not None:
            controller = {**timing, "agent_id": i, **stamped}
            if model.other_inputs:  # which of them it takes from the guidance
                controller["input_topic"] = scenario.input
            controller.update((name, values[i]) for name, values in controller_values.items())
            params[f"/{ns}/controller"] = controller
        if safety is not None:
            params[f"/{ns}/safety"] = {
                **timing,
                "agent_id": i,
                "robot": scenario.robot,
                **stamped,
                "safety_distance_m": float(safety.distance_m),
                "gain": float(safety.gain or 0.0),  # 0: the node's default for what it filters
                "input_topic": scenario.input,
            }
        if scenario.watchdog_s is not None:
            params[f"/{ns}/watchdog"] = {"robot": scenario.robot, **stamped, "timeout_sec": scenario.watchdog_s}
        for stage in pipeline.stages:  # the watchdog (always last) passes the robot standard commands only
            if stage.role != "watchdog":
                params[f"/{ns}/{stage.role}"]["signed_output"] = stage.signed
    if safety is not None and latched:  # what the robots sense
        simulator["qos_overrides"].update(_latched(f"/{robot}/sensed_robots" for robot in scenario.robots))
    return params


def remappings(scenario: Scenario, law: Law, agent: int) -> dict[str, list[str]]:
    """Agent ``agent``'s ROS remapping rules by node role (:meth:`AgentPipeline.remaps
    <choirbot.core.pipeline.AgentPipeline.remaps>`): with a safety filter, the node that
    gives what it filters publishes the nominal command (``cmd_vel_des``...); with a
    watchdog on the robot, the agent's last node publishes ``cmd_vel_agent``...; a robot
    outside its agent's namespace (a Crazyflie's ``cf0``) gets the command on its own
    (``/cf0/cmd_full_state``)."""
    return agent_pipeline(scenario, law).remaps(agent_namespace(agent), scenario.robot_name(agent),
                                                scenario.model.stop_services)  # fmt: skip


#: The rehearsal's simulator clock (Hz): its robots' odometry (20 Hz) and motion capture
#: (100 Hz) are whole divisions of it, whatever the guidance's rate.
REHEARSAL_CLOCK_HZ = 100.0
#: A lab's motion capture as the rehearsal's simulator imitates it: vrpn_mocap's 100 Hz,
#: a frame of latency, sub-millimetre noise, and 2 % of samples lost.
MOCAP_STAND_IN = {
    "mocap_rate_hz": 100.0,
    "mocap_latency_sec": 0.01,
    "mocap_noise_m": 0.0005,
    "mocap_noise_rad": 0.002,
    "mocap_dropout": 0.02,
}


def rehearsal_simulator(scenario: Scenario) -> dict:
    """The simulator of a rehearsal: free-running in real time, its robots as the real
    ones (the model's :attr:`~choirbot.core.robots.RobotModel.rehearsal`: real
    TurtleBot3s, :data:`~choirbot.core.robots.REAL_TURTLEBOT3`; a flyer's own watchdog
    off, the robot's watchdog node lands it), motion capture on."""
    return {"real_time_factor": 1.0, "clock_rate_hz": REHEARSAL_CLOCK_HZ,
            "physics_rate_hz": _physics_rate(scenario, REHEARSAL_CLOCK_HZ), **scenario.model.rehearsal,
            **MOCAP_STAND_IN}  # fmt: skip


def _physics_rate(scenario: Scenario, clock_hz: float) -> float:
    """The least physics rate the scenario's world needs
    (:meth:`~choirbot.core.robots.RobotModel.physics_rate`), a whole number of steps
    per clock tick."""
    needs = scenario.model.physics_rate(scenario.simulator_mode, clock_hz)
    return clock_hz * max(1, math.ceil(needs / clock_hz - 1e-9))


def agent_pipeline(scenario: Scenario, law: Law) -> AgentPipeline:
    """The stages every agent's commands pass through (:mod:`choirbot.core.pipeline`)."""
    return AgentPipeline.of(scenario.model, scenario.input, controller=law.controller is not None,
                            safety=scenario.safety is not None, watchdog=scenario.watchdog_s is not None)  # fmt: skip


def _law_values(cls: type, parameters: dict, n: int) -> dict[str, list]:
    """Per law parameter of ``cls``, every agent's ROS value (from resolved ``parameters``)."""
    return {name: spec.agent_values(parameters[name], n, name) for name, spec in law_parameters(cls).items()}


def _latched(topics: Iterable[str]) -> dict:
    """ROS 2 QoS-override parameters making each topic's publisher transient-local."""
    return {topic: {"publisher": {"durability": "transient_local"}} for topic in topics}

"""Every node's ROS parameters for a formation scenario, keyed by fully qualified name.

This is what the seed's launch file passes to each node; the orchestrator writes it as
a standard ``--params-file``, and ``choirbot_formationcontrol_agent --scenario`` uses
it directly. Runs are in lockstep: the simulator's clock ticks at the guidance rate,
and waits for every robot's command before each step. The agents' nodes then compute
from the stamps of their data, not from /clock: they do not subscribe to it
(``use_sim_time`` false), which saves a callback per node and step.
"""

from __future__ import annotations

import math

from choirbot.communicator import TOPIC_PATTERN
from choirbot.core.scenario import FormationScenario

#: Physics steps per sim second, at least (a whole number of them per clock step).
PHYSICS_RATE_HZ = 200.0
#: Wall seconds an agent waits for a neighbour's round before it holds, and (longer)
#: the simulator for a robot's command before it counts the robot late. Generous:
#: under lockstep sim time stands still meanwhile, and on a loaded machine a round can
#: take a while; a lost neighbour costs it once, not every round.
EXCHANGE_TIMEOUT_SEC = 1.0
LOCKSTEP_TIMEOUT_SEC = 2.0


def node_parameters(
    scenario: FormationScenario,
    real_time_factor: float = 0.0,
    *,
    latched: bool = False,
    pause_at_sec: float | None = None,
) -> dict[str, dict]:
    """``real_time_factor``: the simulator's pace cap (0: as fast as the nodes go);
    ``latched``: every data topic transient-local (for a recording, see
    :data:`choirbot.ros.qos.OVERRIDABLE`); ``pause_at_sec``: the simulator pauses once sim
    time reaches it (for fault injection)."""
    rate = float(scenario.guidance_rate_hz)
    params: dict[str, dict] = {
        "/simulator": {
            "paused": True,
            "lockstep": True,
            "lockstep_timeout_sec": LOCKSTEP_TIMEOUT_SEC,
            "real_time_factor": float(real_time_factor),
            "clock_rate_hz": rate,
            "physics_rate_hz": rate * max(1, math.ceil(PHYSICS_RATE_HZ / rate)),
            "mode": scenario.simulator_mode,
        }
    }
    if pause_at_sec is not None:
        params["/simulator"]["pause_at_sec"] = float(pause_at_sec)
    if latched:
        params["/simulator"]["qos_overrides"] = _latched(f"/{ns}/odom" for ns in scenario.namespaces)
    for i, ns in enumerate(scenario.namespaces):
        in_neigh, out_neigh = scenario.neighbors(i)
        params[f"/{ns}/guidance"] = {
            "use_sim_time": False,
            "lockstep": True,
            "agent_id": i,
            "N": scenario.n,
            "in_neigh": in_neigh,
            "out_neigh": out_neigh,
            "weights": [float(w) for w in scenario.weights[i]],
            "update_frequency": rate,
            "gain": float(scenario.gain),
            "exchange_timeout_sec": EXCHANGE_TIMEOUT_SEC,
        }
        params[f"/{ns}/controller"] = {"use_sim_time": False, "lockstep": True, "agent_id": i}
        if latched:
            params[f"/{ns}/guidance"]["qos_overrides"] = _latched([f"/{ns}/velocity", TOPIC_PATTERN.format(i)])
            params[f"/{ns}/controller"]["qos_overrides"] = _latched([f"/{ns}/cmd_vel"])
    return params


def _latched(topics) -> dict:
    """ROS 2 QoS-override parameters making each topic's publisher transient-local."""
    return {topic: {"publisher": {"durability": "transient_local"}} for topic in topics}

"""Every node's ROS parameters for a formation scenario, keyed by fully qualified name.

This is what the seed's launch file passes to each node; the orchestrator writes it as
a standard ``--params-file``, and ``choirbot_formationcontrol_agent --scenario`` uses
it directly.
"""

from __future__ import annotations

from choirbot.scenario import FormationScenario


def node_parameters(scenario: FormationScenario, real_time_factor: float = 1.0) -> dict[str, dict]:
    params: dict[str, dict] = {"/simulator": {"paused": True, "real_time_factor": float(real_time_factor)}}
    for i, ns in enumerate(scenario.namespaces):
        in_neigh, out_neigh = scenario.neighbors(i)
        params[f"/{ns}/guidance"] = {
            "use_sim_time": True,
            "agent_id": i,
            "N": scenario.n,
            "in_neigh": in_neigh,
            "out_neigh": out_neigh,
            "weights": [float(w) for w in scenario.weights[i]],
            "update_frequency": float(scenario.guidance_rate_hz),
            "gain": float(scenario.gain),
        }
        params[f"/{ns}/controller"] = {"use_sim_time": True, "agent_id": i}
    return params

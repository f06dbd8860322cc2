"""Write node parameters as a standard ROS 2 parameter file (``--params-file``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from choirbot.core.pipeline import ROLES
from choirbot.core.scenario import Scenario, plain_yaml


def write_params_file(path: Path, nodes: dict[str, dict[str, Any]]) -> Path:
    """Write ``{"/ns/node": {name: value}}`` in the ``ros__parameters`` layout.

    Floats stay floats (``3.0``), so a full ROS 2 install reads the same types.
    """
    doc = {node: {"ros__parameters": params} for node, params in nodes.items()}
    path.write_text(plain_yaml(doc))
    return path


def world_parameters(nodes: dict[str, dict[str, Any]], scenario: Scenario) -> dict[str, dict[str, Any]]:
    """Of every node's parameters, those of the nodes that are not an agent's (the
    simulator's, the task table's): what an agent host reads from a file. Its agents'
    own it gives them itself (:mod:`choirbot.runner.agents`), and rcl hands every node
    a process makes the whole file's parameters: a thousand agents' file made each
    node of a group take 13 ms to make instead of 2."""
    agents = {f"/{ns}/{role}" for ns in scenario.namespaces for role in ROLES}
    return {node: params for node, params in nodes.items() if node not in agents}

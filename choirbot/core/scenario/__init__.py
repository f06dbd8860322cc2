"""Scenarios: a team, its graph, its start, and the law it runs, from a YAML file.

A scenario file says which robots (``robot``), how many and where they start
(``target``, ``initial``), who hears whom (``graph``), which guidance class runs at
which rate with which parameters (``guidance``), optionally which controller
(``controller``), and how long the run may take. ``choirbot_examples/scenarios/`` holds
commented examples (``hexagon.yaml``, the seed). Every field is checked before
anything starts, and errors name the file and the field; the law's own parameters are
checked against its class by the runner (:mod:`choirbot.runner.laws`).

This module is where the rest of the toolbox imports scenarios from; they are made in
the modules beside it, one for each part of the work:

- :mod:`choirbot.core.scenario.spec`: :class:`Scenario` and its validation;
- :mod:`choirbot.core.scenario.fields`: the file's top-level fields, listed once;
- :mod:`choirbot.core.scenario.parse`: reading a file, section by section;
- :mod:`choirbot.core.scenario.save`: writing one;
- :mod:`choirbot.core.scenario.presets`: the built-in scenarios;
- :mod:`choirbot.core.yaml_files`: the YAML reader and writer sweeps and parameter files share.
"""

from __future__ import annotations

from choirbot.core.scenario.fields import FIELDS
from choirbot.core.scenario.parse import load_scenario, scenario_document, scenario_from_dict
from choirbot.core.scenario.presets import FORMATION_LAW, LARGE_TEAM, seed_hexagon, team_scenario
from choirbot.core.scenario.save import save_scenario
from choirbot.core.scenario.spec import (
    DEFAULT_EDGE_PERIOD_S,
    NodeSpec,
    SafetySpec,
    Scenario,
    default_safety,
)
from choirbot.core.yaml_files import plain_yaml, read_yaml

__all__ = [
    "DEFAULT_EDGE_PERIOD_S",
    "FIELDS",
    "FORMATION_LAW",
    "LARGE_TEAM",
    "NodeSpec",
    "SafetySpec",
    "Scenario",
    "default_safety",
    "load_scenario",
    "plain_yaml",
    "read_yaml",
    "save_scenario",
    "scenario_document",
    "scenario_from_dict",
    "seed_hexagon",
    "team_scenario",
]

"""An agent's name, ``agent_i``: its nodes' namespace, and the key of its figures and
results. Formatted and read here only, so that the nodes, the runner, the results and
their readers cannot come to disagree on it."""

from __future__ import annotations

import re

_AGENT = re.compile(r"agent_(\d+)")


def agent_namespace(i: int) -> str:
    """Agent ``i``'s name (no leading slash): ``agent_3``."""
    return f"agent_{i}"


def agent_index(name: str) -> int | None:
    """The id an agent's name holds (``agent_3``: 3); None for any other name (a
    robot's own, ``cf0``; the team's ``all``)."""
    match = _AGENT.fullmatch(name)
    return int(match.group(1)) if match else None

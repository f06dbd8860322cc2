"""Which process hosts which agents in the ``groups`` layout: G blocks of contiguous
ids, or a partition of the team a scenario gives (its ``groups:``), each agent in
exactly one group. Plain Python: the scenario checks it, the runner starts by it."""

from __future__ import annotations

from numbers import Integral
from typing import Any

import numpy as np

from choirbot.errors import ScenarioError

#: The groups: each a tuple of agent ids, in the order the groups are started.
Groups = tuple[tuple[int, ...], ...]


def _is_id(value: Any) -> bool:
    return isinstance(value, Integral) and not isinstance(value, bool)


def agent_groups(n: int, spec: Any, where: str = "groups") -> Groups:
    """The groups ``spec`` says for a team of ``n``: a count G (1 to n: G blocks of
    contiguous ids, as even as they divide), or a list of groups, each a list of ids.

    :raises ScenarioError: naming ``where``: a count out of range, an id that is no
        agent's, an agent in no group or in two, an empty group.
    """
    if _is_id(spec):
        if not 1 <= spec <= n:
            raise ScenarioError(f"{where} must be 1 to N = {n} (each group hosts at least one agent), got {spec}")
        return tuple(tuple(int(i) for i in block) for block in np.array_split(np.arange(n), int(spec)))
    if not (isinstance(spec, (list, tuple)) and spec and all(isinstance(g, (list, tuple)) for g in spec)):
        raise ScenarioError(
            f"{where} must be a number of groups or a list of groups (lists of agent ids), got {spec!r}"
        )
    seen: dict[int, int] = {}
    for g, group in enumerate(spec):
        if not group:
            raise ScenarioError(f"{where}[{g}] is empty: a group hosts at least one agent")
        for i in group:
            if not _is_id(i) or not 0 <= i < n:
                raise ScenarioError(f"{where}[{g}] holds {i!r}, not an agent id (0..{n - 1})")
            if i in seen:
                raise ScenarioError(f"{where}: agent {i} is in group {seen[i]} and in group {g}")
            seen[int(i)] = g
    missing = sorted(set(range(n)) - set(seen))
    if missing:
        which = f"agent {missing[0]} is" if len(missing) == 1 else f"agents {', '.join(map(str, missing))} are"
        raise ScenarioError(f"{where}: {which} in no group")
    return tuple(tuple(int(i) for i in group) for group in spec)


def id_ranges(ids: Any) -> str:
    """Agent ids as a reader takes them in: runs of consecutive ids as ``first-last``
    (``0-499``, ``0-9, 20, 30-39``), not five hundred numbers."""
    runs: list[list[int]] = []
    for i in sorted(ids):
        if runs and i == runs[-1][1] + 1:
            runs[-1][1] = i
        else:
            runs.append([i, i])
    return ", ".join(str(a) if a == b else f"{a}-{b}" for a, b in runs)

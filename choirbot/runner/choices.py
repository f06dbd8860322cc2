"""What the runner's options choose beyond what a scenario says: the groups layout's
groups (and when a large team gets them unasked), and what a rehearsal changes in a
scenario. :func:`choirbot.runner.plan.make_plan`'s, apart from it."""

from __future__ import annotations

import os

from choirbot.core.groups import Groups, agent_groups
from choirbot.core.scenario import LARGE_TEAM, Scenario
from choirbot.errors import ScenarioError
from choirbot.runner.options import OptionError, RunOptions

#: A rehearsal's guidance rate unless ``rate`` says otherwise: a real TurtleBot3's
#: odometry comes at about 20 Hz, and its commands go out over Wi-Fi.
REHEARSAL_RATE_HZ = 20.0


def choose_groups(o: RunOptions, sc: Scenario, layout: str) -> Groups:
    """``--groups G`` (the ``groups`` layout: :func:`~choirbot.core.groups.agent_groups`),
    else the scenario's ``groups``; unless told otherwise, a team of more than
    ``LARGE_TEAM`` robots runs in one group a core (measured: docs/speed.md#groups).

    :raises OptionError: for a G that is not 1..N, or another layout."""
    if o.groups is not None:
        if o.layout not in (None, "groups"):
            raise OptionError(f"--groups is the groups layout's; --layout {o.layout} hosts its agents otherwise")
        try:
            return agent_groups(sc.n, o.groups, "--groups")
        except ScenarioError as exc:
            raise OptionError(str(exc)) from None
    if layout == "groups" and sc.groups is None:
        raise OptionError(
            "--layout groups needs --groups G (or the scenario's groups): how many processes host the agents"
        )
    if sc.groups is not None and (o.layout == "groups" or (o.layout is None and not o.rehearsal
                                                           and not o.external_agents)):  # fmt: skip
        return agent_groups(sc.n, sc.groups)  # checked with the scenario
    cores = os.cpu_count() or 1
    if o.layout is not None or o.rehearsal or o.external_agents or sc.n <= LARGE_TEAM or cores < 2:
        return ()
    return agent_groups(sc.n, min(cores, sc.n))  # a large team, on cores it can share


def rehearse(scenario: Scenario, *, rate_given: bool) -> None:
    """What a real deployment changes: TurtleBot3s take TwistStamped, agents take their
    poses from motion capture, every robot (that a zero command stops, or a flyer, which
    its watchdog lands) has a watchdog, and the guidance of a ground robot runs at
    :data:`REHEARSAL_RATE_HZ` (docs/real-robots.md, docs/quadrotors.md)."""
    model = scenario.model
    scenario.enable_stamped_cmd_vel = scenario.enable_stamped_cmd_vel or model.stampable
    scenario.pose_source = "mocap"
    if scenario.watchdog_s is None and model.watchdog is not None:
        scenario.watchdog_s = model.watchdog_timeout_s
    if not rate_given and not model.rehearsal_keeps_rate:  # a flyer's setpoints come at its scenario's rate
        scenario.guidance.rate_hz = REHEARSAL_RATE_HZ

"""A flying team's end: every flyer lands where it is, as Crazyswarm2's ``/all/land``
lands a real team, and the run waits, boundedly, until every one is down."""

from __future__ import annotations

import time

import numpy as np

from choirbot.core.landing import stacked
from choirbot.core.quadrotor import CRAZYFLIE
from choirbot.core.recording import POSITION_COLUMNS, SAMPLE_RATE_HZ, STATE_COLUMNS
from choirbot.runner.events import Events
from choirbot.runner.monitor import MonitorLink
from choirbot.runner.plan import Plan

#: The longest wall wait for every flyer to land, and the height (m) under which a
#: flyer that stays within LANDED_STILL_M (m) for LANDED_FOR_S (sim s) is down (a
#: Crazyflie rests at 0.0125 m; one that crashed onto its side, at 0.06).
LANDING_WALL_S, LANDED_Z_M, LANDED_FOR_S, LANDED_STILL_M = 60.0, 0.07, 1.0, 0.005


def land_team(plan: Plan, link: MonitorLink, events: Events) -> None:
    """Land every flyer (``/all/land``), warning of any above another, and wait until
    every one is down.

    :raises RunError: when they are not down within :data:`LANDING_WALL_S`.
    """
    from crazyflie_interfaces.srv import Land

    deadline = time.monotonic() + LANDING_WALL_S
    sc, states = plan.scenario, link.monitor.recording.states
    body = (2 * sc.model.footprint_radius, CRAZYFLIE.height)
    above = stacked(np.asarray(states[-1])[:, POSITION_COLUMNS[3]], *body) if states else []
    for upper, lower, gap in above:
        events.warning(f"warning: {sc.robots[upper]} is above {sc.robots[lower]} ({gap:.3f} m aside): "
                       "landing where they are, it comes down on it")  # fmt: skip
    bound = f"landing took longer than {LANDING_WALL_S:g} s of wall time"
    link.call("/all/land", deadline, bound, Land)

    def down() -> bool:  # every flyer low and still for a second: on the floor, upright or not
        recent = link.monitor.recording.states[-round(SAMPLE_RATE_HZ * LANDED_FOR_S) :]
        if len(recent) < SAMPLE_RATE_HZ * LANDED_FOR_S:
            return False
        states = np.array(recent)
        z = states[:, :, STATE_COLUMNS.index("z")]  # heights only: a climb rate from motion capture's is too noisy
        return bool(np.all(z < LANDED_Z_M) and np.all(np.ptp(z, axis=0) < LANDED_STILL_M))

    link.spin_until(down, deadline, "every flyer to land", bound)

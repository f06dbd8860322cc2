"""A team's samples, taken by their stamps: what a run records, whatever the arrival order."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: Samples per sim second of a run's recording (trajectories.csv, the metrics, the views).
SAMPLE_RATE_HZ = 20.0
#: What a recording holds of each robot at each sample: position and heading, forward
#: speed (an integrator's: its speed) and turn rate, and height and climb rate (zero
#: for ground robots).
STATE_COLUMNS = ("x", "y", "yaw", "v", "w", "z", "vz")
#: The columns of a position in 2 or 3 dimensions.
POSITION_COLUMNS = {2: [0, 1], 3: [0, 1, 5]}


def positions_of(states: np.ndarray, dims: int) -> np.ndarray:
    """The positions (..., N, dims) of states (..., N, len(STATE_COLUMNS)): x and y, and
    for a model that flies (``dims`` 3) z."""
    return np.asarray(states)[..., POSITION_COLUMNS[dims]]


@dataclass
class Recording:
    """Samples of every robot: ``times`` (T,), ``states`` (T, N, 7) as :data:`STATE_COLUMNS`.

    :meth:`add` takes the robots' states one by one; a sample is the states of every
    robot with one stamp (the simulator publishes them together), the first complete
    stamp of each ``period_ns`` of sim time. So a recording depends only on the stamps,
    not on when messages arrive (or on whether the first ones were missed while
    discovery settled).
    """

    n: int
    period_ns: int
    times: list[float] = field(default_factory=list)
    states: list[np.ndarray] = field(default_factory=list)
    _pending: dict[int, np.ndarray] = field(default_factory=dict)  # stamp -> states, robots missing
    _last_period: int | None = None

    def add(self, i: int, stamp_ns: int, state: tuple) -> bool:
        """Robot ``i``'s state at ``stamp_ns``; whether it completed a sample."""
        if not self._wanted(stamp_ns):
            return False
        if stamp_ns not in self._pending and len(self._pending) >= 100:  # a robot went silent: forget old stamps
            del self._pending[min(self._pending)]
        states = self._pending.setdefault(stamp_ns, np.full((self.n, len(STATE_COLUMNS)), np.nan))
        states[i] = state
        if np.isnan(states).any():
            return False
        self._pending = {t: s for t, s in self._pending.items() if t > stamp_ns}
        return self.add_team(stamp_ns, states)

    def add_team(self, stamp_ns: int, states: np.ndarray) -> bool:
        """Every robot's state (N, 7) at ``stamp_ns``; whether it made a sample."""
        if not self._wanted(stamp_ns):
            return False
        self._last_period = stamp_ns // self.period_ns
        self.times.append(stamp_ns * 1e-9)
        self.states.append(states)
        return True

    def _wanted(self, stamp_ns: int) -> bool:
        """Whether ``stamp_ns`` is in a sample period that has no sample yet (and not older)."""
        return self._last_period is None or stamp_ns // self.period_ns > self._last_period

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.times), np.array(self.states).reshape(len(self.times), self.n, len(STATE_COLUMNS))

"""A thousand robots: a user's law from a file runs on them in groups and ends where the
same law integrated in plain numpy ends, to the last bit; the robots exposed alone have
topics of their own."""

import csv
from pathlib import Path

import numpy as np
import pytest
import yaml

from choirbot.core.recording import STATE_COLUMNS
from choirbot.ros.figures import PUBLISHED, read_figures
from choirbot.runner import run

SCENARIOS = Path(__file__).resolve().parents[1] / "choirbot_examples" / "scenarios"

#: A user's law, in a file of theirs: every agent moves its offset from its place
#: towards its neighbours' (the neighbours taken in id order, so that the reference
#: below adds in the same order).
LAW = """
import numpy as np

from choirbot.guidance import DistributedControlGuidance, LawParameter


class PlaceConsensus(DistributedControlGuidance):
    gain = LawParameter(0.1, "1/s", positive=True)
    place = LawParameter(kind="floats", per_agent=True, length=3, derive=lambda scenario: scenario.target,
                         description="this agent's place (m)")

    def shared_state(self):
        return self.current_pose.position - self.place

    def evaluate_velocity(self, neigh_data):
        mine = self.shared_state()
        u = np.zeros(3)
        for j in sorted(neigh_data):
            u += neigh_data[j] - mine
        return self.gain * u
"""


def place_consensus(start: np.ndarray, places: np.ndarray, adjacency: np.ndarray, steps: int,
                    gain: float, dt: float) -> list[np.ndarray]:  # fmt: skip
    """The same law on single integrators, in numpy: positions (N, 2) at every step,
    each agent's input from the positions of that step, held over it."""
    neighbours = [np.nonzero(adjacency[:, i])[0] for i in range(len(start))]
    positions = [start]
    for _ in range(steps):
        p = positions[-1]
        s = np.column_stack([p, np.zeros(len(p))]) - places
        u = np.zeros_like(s)
        for i, heard in enumerate(neighbours):
            for j in heard:
                u[i] += s[j] - s[i]
        u = gain * u
        assert np.linalg.norm(u[:, :2], axis=1).max() < 1.0  # under the speed limit: nothing clamped
        positions.append(p + dt * u[:, :2])
    return positions


@pytest.mark.slow
def test_a_law_from_a_file_runs_on_a_thousand_robots_in_groups_exactly_as_in_numpy(tmp_path):
    (tmp_path / "place_consensus.py").write_text(LAW)
    doc = yaml.safe_load((SCENARIOS / "large_team.yaml").read_text())
    doc["guidance"] = {"class": "place_consensus:PlaceConsensus", "rate_hz": 10.0, "parameters": {"gain": 0.1}}
    doc["duration_s"] = 1.0
    doc["expose"] = [0, 999]
    (tmp_path / "team.yaml").write_text(yaml.safe_dump(doc))
    events = []
    result = run(tmp_path / "team.yaml", out=tmp_path / "run", plots=False, startup_timeout=300,
                 on_event=events.append)  # fmt: skip
    assert result.complete and result.metrics["layout"] == "groups", result.metrics.get("end_reason")
    assert any("1000 robots: layout groups" in e.message for e in events)
    scenario = result.plan.scenario
    with open(tmp_path / "run" / "trajectories.csv") as f:
        rows = np.array([[float(v) for v in row] for row in list(csv.reader(f))[1:]])  # float(): exact
    times, states = rows[:, 0], rows[:, 1:].reshape(len(rows), scenario.n, len(STATE_COLUMNS))
    assert scenario.n == 1000 and len(times) == 11 and times[-1] == pytest.approx(1.0)
    expected = place_consensus(states[0, :, :2], scenario.target, scenario.adjacency, 10, 0.1, 0.1)
    for k in range(len(times)):
        np.testing.assert_array_equal(states[k, :, :2], expected[k], err_msg=f"step {k}")
    assert np.abs(expected[-1] - expected[0]).max() > 0.01  # they moved
    # robots 0 and 999 alone have their own topics; an agent's data go on DDS if another group hears it
    published = read_figures(tmp_path / "run" / "logs" / "figures")[PUBLISHED]
    for topic in ("odom", "velocity"):
        assert sorted(t for t in published if t.endswith(f"/{topic}")) == [f"/agent_0/{topic}", f"/agent_999/{topic}"]
    group = {i: g for g, ids in enumerate(result.plan.groups) for i in ids}
    elsewhere = {i for i in range(scenario.n) if any(group[j] != group[i] for j in scenario.neighbors(i)[1])}
    assert 0 < len(elsewhere) < 200
    wire = {f"/agent_{i}/communicator" for i in elsewhere | {0, 999}}
    assert {t for t in published if t.endswith("/communicator")} == wire

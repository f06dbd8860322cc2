"""A law that gives no usable input (NaN, a wrong length) or raises: its robot holds,
the run says so at once and names the agent, counts every held round by reason, and a
run in which a law never gave a usable input is no success."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from choirbot.guidance.distributed_control import HELD_OUTPUT, HELD_RAISED, usable_input
from choirbot.runner import RunEvent, run

LAW = """
import numpy as np

from choirbot.guidance import DistributedControlGuidance


class Faulty(DistributedControlGuidance):
    def evaluate_velocity(self, neigh_data):
        if self.agent_id == 1:
            return np.array([np.nan, 0.0])
        if self.agent_id == 2:
            np.linalg.inv(np.zeros((2, 2)))  # raises inside numpy: the report names this line
        if self.agent_id == 3:
            return np.zeros(4)
        return np.zeros(2)
"""


def test_a_law_s_result_is_usable_if_it_is_2_or_3_finite_numbers():
    np.testing.assert_array_equal(usable_input([1.0, 2.0]), [1.0, 2.0, 0.0])
    np.testing.assert_array_equal(usable_input(np.ones(3)), np.ones(3))
    assert usable_input(np.array([np.nan, 0.0])) == "returned array([nan,  0.]), not 2 or 3 finite numbers"
    assert usable_input(np.zeros(4)).startswith("returned array([0., 0., 0., 0.]), not 2 or 3")
    assert usable_input(None) == "returned None, not 2 or 3 finite numbers"
    assert usable_input("fast").startswith("returned 'fast'")


@pytest.mark.slow
def test_an_agent_whose_law_gives_nothing_usable_holds_is_named_at_once_and_the_run_fails(tmp_path):
    (tmp_path / "faulty.py").write_text(LAW)
    scenario = {"robot": "single_integrator", "graph": "ring", "name": "faulty",
                "initial": {"positions": [[0, 0], [2, 0], [2, 2], [0, 2]]},
                "guidance": {"class": "faulty:Faulty"}, "duration_s": 1.0}  # fmt: skip
    (tmp_path / "faulty.yaml").write_text(yaml.safe_dump(scenario))
    events: list[RunEvent] = []
    result = run(tmp_path / "faulty.yaml", out=tmp_path / "run", plots=False, on_event=events.append)
    assert not result.succeeded and result.complete  # it ran its duration, but three laws never worked
    warnings = [e.message for e in events if e.kind == "warning"]
    assert "warning: agent_1's law returned array([nan,  0.]), not 2 or 3 finite numbers: holding" in warnings
    raised = [w for w in warnings if w.startswith("warning: agent_2's law raised LinAlgError: Singular matrix")]
    assert len(raised) == 1 and f"{tmp_path / 'faulty.py'}, line 12" in raised[0], warnings
    assert any(w.startswith("warning: agent_3's law returned array([0., 0., 0., 0.])") for w in warnings), warnings
    started = [i for i, e in enumerate(events) if e.message.startswith("all 4 agents up")]
    ended = [i for i, e in enumerate(events) if e.kind == "ended"]
    assert started[0] < events.index(next(e for e in events if e.message.startswith("warning: agent_1"))) < ended[0]
    held = result.metrics["held_steps"]
    rounds = held["agent_0"]["usable"]
    assert rounds >= 100 and held["agent_0"]["held"] == {}  # 1 s at 100 Hz
    assert held["agent_1"] == {"usable": 0, "held": {HELD_OUTPUT: rounds}}
    assert held["agent_2"] == {"usable": 0, "held": {HELD_RAISED: rounds}}
    assert held["agent_3"] == {"usable": 0, "held": {HELD_OUTPUT: rounds}}
    assert result.metrics["law_never_usable"] == ["agent_1", "agent_2", "agent_3"]
    final = np.array(result.metrics["final_positions_m"])
    np.testing.assert_array_equal(final[1:], [[2, 0], [2, 2], [0, 2]])  # they held where they stood

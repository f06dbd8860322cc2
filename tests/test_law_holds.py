"""A law that gives no usable input (NaN, a wrong length) or raises, a control law or an
optimisation law: its robot holds, the run says so at once and names the agent, counts
every held round by reason, and a run in which a law raised or never gave a usable
input is no success; one in which no law ever gives one ends at once."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from choirbot.core.naming import agent_namespace
from choirbot.guidance.distributed_control import HELD_OUTPUT, HELD_RAISED, HELD_SOLVE, LAW_FAILING_S, usable_input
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
    # named as it happens, in the run (its first round may come before the runner says
    # every agent is up: the paused simulator's first step is out by then), not at its end
    ended = [i for i, e in enumerate(events) if e.kind == "ended"]
    assert events.index(next(e for e in events if e.message.startswith("warning: agent_1"))) < ended[0]
    held = result.metrics["held_steps"]
    rounds = held["agent_0"]["usable"]
    assert rounds >= 100 and held["agent_0"]["held"] == {}  # 1 s at 100 Hz
    assert held["agent_1"] == {"usable": 0, "held": {HELD_OUTPUT: rounds}}
    assert held["agent_2"] == {"usable": 0, "held": {HELD_RAISED: rounds}}
    assert held["agent_3"] == {"usable": 0, "held": {HELD_OUTPUT: rounds}}
    assert result.metrics["law_never_usable"] == ["agent_1", "agent_2", "agent_3"]
    final = np.array(result.metrics["final_positions_m"])
    np.testing.assert_array_equal(final[1:], [[2, 0], [2, 2], [0, 2]])  # they held where they stood


OPTIMISATION = """
import numpy as np

from choirbot.guidance import OptimizationGuidance


class Broken(OptimizationGuidance):
    def message_shape(self):
        return (2,)

    def begin_solve(self):
        self.estimate = self.current_pose.position[:2].copy()

    def message(self):
        return self.estimate

    def update(self, received):
        if self.agent_id in BROKEN and self.solve_round >= FROM_ROUND:
            raise RuntimeError("my update is broken")
        return False

    def finish(self):
        self.goal = self.estimate
"""
CONTROL = """
from choirbot.guidance import DistributedControlGuidance


class Broken(DistributedControlGuidance):
    def evaluate_velocity(self, neigh_data):
        raise RuntimeError("my law is broken")
"""


def broken_scenario(folder, source: str, duration_s: float) -> Path:
    (folder / "broken.py").write_text(source)
    scenario = {"robot": "single_integrator", "graph": "ring", "name": "broken",
                "initial": {"positions": [[0, 0], [2, 0], [2, 2], [0, 2]]},
                "guidance": {"class": "broken:Broken", "rate_hz": 20.0}, "duration_s": duration_s}  # fmt: skip
    (folder / "broken.yaml").write_text(yaml.safe_dump(scenario))
    return folder / "broken.yaml"


@pytest.mark.slow
def test_an_optimisation_law_that_raises_is_named_at_once_and_the_run_fails(tmp_path):
    source = "BROKEN, FROM_ROUND = (2,), 5\n" + OPTIMISATION
    scenario = broken_scenario(tmp_path, source, 2.0)
    done = subprocess.run([sys.executable, "-m", "choirbot.cli", "run", str(scenario), "--out", str(tmp_path / "run"),
                           "--no-plots"], capture_output=True, text=True, timeout=300)  # fmt: skip
    assert done.returncode == 1, done.stdout + done.stderr
    named = (f"warning: agent_2's law update() raised RuntimeError: my update is broken ({tmp_path / 'broken.py'}, "
             "line 20): holding")  # fmt: skip
    assert named in done.stderr.splitlines(), done.stderr
    assert "warning: the law of agent_2 raised: the run is no success" in done.stderr.splitlines(), done.stderr
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["law_raised"] == ["agent_2"] and metrics["end_reason"] == "ran the whole duration_s 2 s of sim time"
    held = metrics["held_steps"]
    assert held["agent_2"]["usable"] == 5 and held["agent_2"]["held"][HELD_RAISED] >= 35  # rounds 5 to the end
    others = [agent_namespace(i) for i in (0, 1, 3)]
    assert all(list(held[ns]["held"]) == [HELD_SOLVE] for ns in others), held  # the solve failed for all
    assert metrics["solves"][0]["failed"]["agent_2"].startswith("update() raised RuntimeError: my update is broken")


@pytest.mark.slow
@pytest.mark.parametrize("source", [CONTROL, "BROKEN, FROM_ROUND = range(4), 0\n" + OPTIMISATION],
                         ids=["control", "optimisation"])  # fmt: skip
def test_a_team_whose_every_law_raises_from_the_start_ends_at_once(tmp_path, source):
    result = run(broken_scenario(tmp_path, source, 30.0), out=tmp_path / "run", plots=False)
    assert not result.succeeded and result.complete
    assert result.end_reason.startswith("no agent's law gave a usable input in its first 1 s of sim time")
    assert result.metrics["sim_time_s"] == LAW_FAILING_S - 1 / 20  # at its 20th round held: round 19
    assert result.metrics["law_raised"] == result.metrics["law_never_usable"] == [agent_namespace(i) for i in range(4)]


def test_a_law_that_raised_only_after_the_run_s_end_does_not_fail_the_run():
    from choirbot.guidance.figures import HELD_STEPS, LAW_HOLDS
    from choirbot.runner.report import failed_laws, rounds_until

    holds = {f"{ns} {HELD_RAISED}": {"agent": ns, "reason": HELD_RAISED, "what": "raised", "t": t}
             for ns, t in ((agent_namespace(0), 1.0), (agent_namespace(1), 4.1))}  # fmt: skip
    rounds = {"agent_0": {"runs": [["usable", 0.0, 10], [HELD_RAISED, 1.0, 40]]},
              "agent_1": {"runs": [["usable", 0.0, 41], [HELD_RAISED, 4.1, 9]]},
              "agent_2": {"runs": [[HELD_OUTPUT, 0.0, 41], ["usable", 4.1, 9]]}}  # fmt: skip
    figures = {LAW_HOLDS: holds, HELD_STEPS: rounds}
    assert failed_laws(figures, rounds_until(figures, 4.0, 0.1), 4.0) == {
        "law_raised": ["agent_0"],
        "law_never_usable": ["agent_2"],
    }
    assert failed_laws(figures, rounds_until(figures, 4.1, 0.1), 4.1) == {
        "law_raised": ["agent_0", "agent_1"]
    }  # agent_2's law worked at 4.1 s
    assert rounds_until(figures, 2.05, 0.1) == {"agent_0": {"usable": 10, "held": {HELD_RAISED: 11}},
                                               "agent_1": {"usable": 21, "held": {}},
                                               "agent_2": {"usable": 0, "held": {HELD_OUTPUT: 21}}}  # fmt: skip
    assert failed_laws({}, {}, 4.0) == {}


def test_rounds_are_logged_in_runs_of_one_outcome_and_counted_up_to_a_time():
    from choirbot.core.rounds import USABLE, RoundLog, counts_until

    log = RoundLog()
    for t, outcome in [
        (0.0, USABLE),
        (0.1, USABLE),
        (0.2, USABLE),
        (0.3, HELD_RAISED),
        (0.4, HELD_RAISED),
        (0.5, USABLE),
    ]:
        log.add(outcome, t)
    report = log.report()
    assert report == {"usable": 4, "held": {HELD_RAISED: 2},
                      "runs": [[USABLE, 0.0, 3], [HELD_RAISED, 0.3, 2], [USABLE, 0.5, 1]]}  # fmt: skip
    assert counts_until(report, 0.35, 0.1) == {"usable": 3, "held": {HELD_RAISED: 1}}
    assert counts_until(report, 9.0, 0.1) == {"usable": 4, "held": {HELD_RAISED: 2}}

"""Lockstep repeats in every layout, whatever the load: the flagship in ``per-agent``
and ``per-node`` beside a busy loop per core ends where ``single`` ends, to the last
bit, and an agent that takes seconds over one round (its process alive, only slow) is
waited for, not dropped, so its run is the same run too."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import cpu_hogs
from test_run_formation import assert_nothing_left

from choirbot.runner import run
from choirbot.runner.plan import FLAGSHIP

pytestmark = pytest.mark.slow

#: Sim seconds of each run: some 250 lockstep steps of the flagship, each a chain of
#: messages between 8 or 14 processes.
DURATION_S = 2.5

#: The flagship's law, but agent 2 takes 2.5 s over one round, as a solver might: more
#: than a neighbour's wait (``exchange_timeout_sec``, 1 s) and the simulator's
#: (``lockstep_timeout_sec``, 2 s) on wall-clock timeouts alone.
SLOW_LAW = """
import time
from choirbot.guidance import FormationControlGuidance

class SlowOnce(FormationControlGuidance):
    def evaluate_velocity(self, neigh_data):
        if self.agent_id == 2 and self.round_number == 120:
            time.sleep(2.5)
        return super().evaluate_velocity(neigh_data)
"""


def single_end(out: Path) -> list:
    result = run(FLAGSHIP, out=out, plots=False, duration=DURATION_S)
    assert result.complete, result.end_reason
    return result.metrics["final_positions_m"]


@pytest.fixture(scope="module")
def alone(tmp_path_factory) -> list:
    """Where the flagship's first DURATION_S of sim time end in ``single``, idle."""
    return single_end(tmp_path_factory.mktemp("single"))


@pytest.mark.parametrize(("layout", "processes"), [("per-agent", 8), ("per-node", 14)])
def test_the_flagship_ends_where_single_ends_in_every_layout_three_times_beside_busy_loops(
    tmp_path, alone, layout, processes
):
    with cpu_hogs():
        for k in range(3):
            out = tmp_path / f"{layout}-{k}"
            result = run(FLAGSHIP, out=out, plots=False, duration=DURATION_S, layout=layout)
            assert result.complete, result.end_reason
            m = result.metrics
            assert m["layout"] == layout and m["processes"] == processes
            assert m["final_positions_m"] == alone, (layout, k)  # to the last bit
            assert m["performance"]["late_steps"] == {}, (layout, k)
            assert_nothing_left(out)


@pytest.mark.parametrize("layout", ["single", "per-agent"])
def test_an_agent_slow_for_seconds_is_waited_for_and_the_run_is_the_same(tmp_path, alone, layout):
    scenario = tmp_path / "slow.yaml"
    law = "class: choirbot.guidance:FormationControlGuidance"
    text = FLAGSHIP.read_text()
    assert law in text
    scenario.write_text(text.replace(law, "class: slow_law:SlowOnce"))
    (tmp_path / "slow_law.py").write_text(SLOW_LAW)
    result = run(scenario, out=tmp_path / layout, plots=False, duration=DURATION_S, layout=layout)
    assert result.complete, result.end_reason
    m = result.metrics
    assert m["performance"]["stepping_wall_time_s"] > 2.5  # the stall happened
    assert m["final_positions_m"] == alone  # to the last bit
    assert m["performance"]["late_steps"] == {}
    assert all(not rounds["held"] for rounds in m["held_steps"].values()), m["held_steps"]  # nobody held

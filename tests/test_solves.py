"""An optimisation guidance's solves on their own, without DDS: which solve is newest and
when it begins, the header every message carries, why a running solve cannot go on,
what the run is told of each solve's end, which scenarios a team can solve on, and the
drive to the goal a solve gives."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from test_control_rounds import Logger, handed_over

from choirbot.core import graphs
from choirbot.core.planner import PointToPointPlanner
from choirbot.errors import ScenarioError
from choirbot.guidance.control_rounds import HELD_RAISED
from choirbot.guidance.figures import LAW_ERRORS, SOLVES
from choirbot.guidance.solves import Solves, check_solvable


def solves(at_start: bool = True, now=lambda: 0.0) -> Solves:
    return Solves("agent_3", at_start, (2,), 20.0, Logger(), monotonic=now)


def test_the_first_solve_begins_at_round_0_only_when_the_law_solves_at_start():
    first = solves()
    assert (first.solve, first.start, first.header) == (1, 0, (0, 1, 0))
    assert first.due(0) and first.due(7)  # a late first round still begins it
    first.begin()
    assert not first.due(8) and (first.begun, first.begun_at, first.solving) == (1, 0, True)
    waiting = solves(at_start=False)
    assert (waiting.solve, waiting.start, waiting.header) == (0, None, (0, 0, 0))
    assert not waiting.due(1000)


def test_only_word_of_a_newer_solve_is_taken_and_it_begins_at_its_start():
    s = solves()
    s.begin()
    assert not s.hear(1, 40) and s.start == 0  # the one it knows of
    assert s.hear(3, 40) and (s.solve, s.start) == (3, 40)
    assert not s.hear(2, 50) and (s.solve, s.start) == (3, 40)  # older: ignored
    assert not s.due(39) and s.due(40)
    s.set_message(np.array([1.0, 2.0]))
    assert s.header == (1, 3, 40)  # a round of solve 1, though it knows of 3
    s.begin()
    assert (s.begun, s.begun_at, s.rounds, s.header) == (3, 40, 0, (0, 3, 40))  # no message of it yet


def test_a_solve_is_left_for_a_newer_one_and_the_agent_says_so():
    s = solves()
    s.begin()
    s.rounds = 5
    s.leave_if_superseded()
    assert s.solving and s._logger.lines == []
    s.hear(2, 30)
    s.leave_if_superseded()
    assert not s.solving and s._logger.lines == [("info", "solve 1 left at its round 5: solve 2 is coming")]
    s.leave_if_superseded()
    assert len(s._logger.lines) == 1


def test_a_solve_cannot_go_on_without_every_neighbour_s_round_of_it():
    s = solves()
    s.hear(2, 10)
    s.begin()
    assert s.stalled({4, 1}, {}, 0.5) == "no data from agent(s) [1, 4] within 0.5 s"
    assert s.stalled(set(), {1: 2, 4: 2}, 0.5) == ""
    assert s.stalled(set(), {1: 2, 4: 0, 5: 1}, 0.5) == (
        "agent(s) [4, 5] sent no round of solve 2 (theirs failed or never began)"
    )


def test_the_run_is_told_of_each_solve_s_end_and_of_the_law_s_errors(tmp_path, monkeypatch):
    figures = handed_over(tmp_path, monkeypatch)
    clock = SimpleNamespace(now=1.0)
    s = solves(now=lambda: clock.now)
    s.hear(2, 40)
    s.begin()  # solve 2, begun at round 40: t = 2 s
    s.rounds, clock.now = 7, 3.5
    s.done(lambda: {"cost": 1.5})
    assert figures()[SOLVES]["agent_3 solve 2"] == {"solve": 2, "rounds": 7, "t": 2.0, "start_round": 40,
                                                    "wall_s": 2.5, "cost": 1.5}  # fmt: skip
    s.set_message(np.ones(2))
    s.fail(HELD_RAISED, "update() raised")
    assert (s.solving, s.message_of, s.failed) == (False, 0, (HELD_RAISED, "update() raised"))
    assert figures()[SOLVES]["agent_3 solve 2"] == {"solve": 2, "rounds": 7, "t": 2.0, "failed": "update() raised"}
    assert s._logger.lines[-2:] == [("info", "solve 2 done in 7 rounds"),
                                    ("error", "solve 2 failed at its round 7: update() raised; holding")]  # fmt: skip
    s.begin()
    assert s.failed is None  # a new solve: nothing to hold for
    s.law_error("task list 3", "no answer", 50)
    s.law_error("task list 4", "no answer", 61)
    assert figures()[LAW_ERRORS] == {"agent_3 error 1": "t = 2.5 s: task list 3: no answer",
                                     "agent_3 error 2": "t = 3.05 s: task list 4: no answer"}  # fmt: skip


def test_a_team_solves_only_on_a_fixed_strongly_connected_graph():
    def scenario(adjacency, p=1.0):
        return SimpleNamespace(adjacency=np.asarray(adjacency), edge_probability=p,
                               guidance=SimpleNamespace(cls="law.py:Law"))  # fmt: skip

    check_solvable(scenario(graphs.ring(4)))
    with pytest.raises(ScenarioError, match=r"law\.py:Law solves on the graph as it is"):
        check_solvable(scenario(graphs.ring(4), p=0.5))
    chain = [[0, 1, 0], [0, 0, 1], [0, 0, 0]]  # 0 -> 1 -> 2: nothing comes back to 0
    with pytest.raises(ScenarioError, match=r"agent 0 never hears from agents \[1, 2\]"):
        check_solvable(scenario(chain))
    with pytest.raises(ScenarioError, match=r"agents \[1, 2\] never hear from agent 0"):
        check_solvable(scenario(np.array(chain).T))


def test_the_drive_to_a_goal_stops_there_and_says_once_that_it_arrived():
    from choirbot.guidance.optimization import GoalDrive  # a node's module: it loads rclpy

    planner, drive = PointToPointPlanner(gain=1.0, max_speed=0.5, arrival_m=0.1), GoalDrive()
    u, arrived = drive.input(planner, np.zeros(3), None)
    assert not arrived and not u.any()
    u, arrived = drive.input(planner, np.zeros(3), np.array([2.0, 0.0]))
    np.testing.assert_allclose(u, [0.5, 0.0, 0.0])
    assert not arrived
    assert drive.input(planner, np.array([1.95, 0.0, 0.0]), np.array([2.0, 0.0]))[1]
    u, arrived = drive.input(planner, np.array([1.95, 0.0, 0.0]), np.array([2.0, 0.0]))
    assert not arrived and not u.any()  # said once
    drive.arrived = False  # a solve finished: its goal is new
    assert drive.input(planner, np.array([1.95, 0.0, 0.0]), np.array([2.0, 0.0]))[1]

"""The lockstep gate and the rule it waits by (slow is not dead), on wall times given
by the test: no DDS, no clock (tests/test_lockstep.py drives the real simulator)."""

import pytest

from choirbot.core.alive_wait import ALIVE_WAIT_SEC, AliveWait
from sim_bridge.lockstep import ALIVE_COMMAND_WAIT_SEC, RESEND_SEC, LockstepGate

TIMEOUT = 2.0  # the gate's lockstep_timeout_sec here


def gone(name: str) -> bool:
    return False


def alive(name: str) -> bool:
    return True


def answered(gate: LockstepGate, robots: list[str], at: float) -> None:
    """A step published at ``at`` that every one of ``robots`` answered."""
    gate.open(robots, at)
    for name in robots:
        gate.arrive(name)


def test_a_gone_sender_is_given_the_timeout_a_live_or_unheard_one_the_alive_wait():
    wait = AliveWait(1.0)
    assert wait.alive_sec == ALIVE_WAIT_SEC
    assert wait.limit(5.0, heard=True, alive=lambda: False) == 1.0
    assert wait.limit(5.0, heard=True, alive=lambda: True) == ALIVE_WAIT_SEC
    assert wait.limit(5.0, heard=False, alive=lambda: False) == ALIVE_WAIT_SEC  # its start-up
    assert wait.limit(5.0, heard=True) == 1.0  # aliveness not asked for: it does not count
    assert AliveWait(15.0).limit(5.0, heard=False) == 15.0  # never less than the timeout
    assert not wait.over(1.0, heard=True, alive=lambda: False) and wait.over(1.01, heard=True, alive=lambda: False)
    assert not wait.over(ALIVE_WAIT_SEC, heard=False) and wait.over(ALIVE_WAIT_SEC + 0.01, heard=False)


def test_aliveness_is_asked_only_once_the_timeout_has_passed():
    asked = []
    ask = lambda: asked.append(1) or False  # noqa: E731
    wait = AliveWait(1.0)
    assert wait.limit(0.5, heard=True, alive=ask) == 1.0 and not asked  # the graph is not queried every message
    assert wait.limit(1.5, heard=True, alive=ask) == 1.0 and len(asked) == 1
    assert wait.limit(1.5, heard=False, alive=ask) == ALIVE_WAIT_SEC and len(asked) == 1  # unheard: no need


def test_the_simulator_outlasts_a_round_that_waits_for_a_live_neighbour():
    """A robot's command comes after its agent's round, which may wait ALIVE_WAIT_SEC."""
    assert ALIVE_COMMAND_WAIT_SEC > ALIVE_WAIT_SEC


def test_a_step_advances_only_once_every_robot_waited_for_has_answered():
    gate = LockstepGate(TIMEOUT, 0.0)
    assert not gate.due(0.0)  # no step published yet
    gate.open(["a", "b"], 0.0)
    assert not gate.due(0.0)
    assert gate.arrive("a") is False and not gate.due(0.01)
    gate.arrive("b")
    assert gate.due(0.02)
    gate.open(["a", "b"], 0.03)  # the next step: nobody has answered it
    assert not gate.due(0.04)


def test_the_pace_spaces_the_steps_and_catches_up_only_a_little():
    gate = LockstepGate(TIMEOUT, 0.25)
    answered(gate, ["a"], 0.0)
    assert gate.due(0.0)
    answered(gate, ["a"], 0.0)
    assert not gate.due(0.2) and gate.due(0.25)  # a tick's wall time apart
    steps = 0
    while steps < 100:  # stalled until 5 s, 18 steps behind: it catches up 0.1 s, not the 18
        answered(gate, ["a"], 5.0)
        if not gate.due(5.0):
            break
        steps += 1
    assert steps == 2  # the one due then, and the one due 0.1 s before
    assert gate.due(5.16)  # then paced again: a tick after that


def test_a_robot_whose_sender_has_gone_is_late_after_the_timeout_and_waited_for_again_once_back():
    gate = LockstepGate(TIMEOUT, 0.0)
    answered(gate, ["a", "b"], 0.0)  # both heard from once
    gate.open(["a", "b"], 10.0)
    gate.arrive("a")
    assert gate.look(11.9, gone).late == [] and not gate.due(11.9)
    overdue = gate.look(12.1, gone)
    assert (overdue.late, overdue.waited_for) == (["b"], TIMEOUT)
    assert gate.late_steps == {"b": 1} and gate.late == {"b"}
    assert gate.due(12.1)  # b is no longer waited for
    answered(gate, ["a"], 13.0)
    gate.open(["a", "b"], 13.0)
    gate.arrive("a")
    assert gate.due(13.0) and gate.look(20.0, gone).late == []  # not waited for, so never late again
    assert gate.arrive("b") is True and gate.late == set()  # its commands are back
    gate.open(["a", "b"], 21.0)
    gate.arrive("a")
    assert not gate.due(21.0)  # b is waited for again
    assert gate.look(23.1, gone).late == ["b"] and gate.late_steps == {"b": 2}


def test_a_robot_whose_sender_is_alive_is_waited_for_up_to_the_alive_wait():
    gate = LockstepGate(TIMEOUT, 0.0)
    answered(gate, ["a", "b"], 0.0)
    gate.open(["a", "b"], 1.0)
    gate.arrive("a")
    assert gate.look(1.0 + 5 * TIMEOUT, alive).late == []  # slow, not dead
    overdue = gate.look(1.0 + ALIVE_COMMAND_WAIT_SEC + 0.01, alive)
    assert (overdue.late, overdue.waited_for) == (["b"], ALIVE_COMMAND_WAIT_SEC)  # stuck


def test_a_robot_not_heard_from_yet_is_given_its_start_up_even_with_no_live_sender():
    gate = LockstepGate(TIMEOUT, 0.0)
    gate.open(["a", "b"], 0.0)
    gate.arrive("a")
    assert gate.look(3 * TIMEOUT, gone).late == []
    assert gate.look(ALIVE_COMMAND_WAIT_SEC + 0.01, gone).late == ["b"]


def test_a_step_is_sent_again_once_per_interval_to_those_that_have_not_answered():
    gate = LockstepGate(TIMEOUT, 0.0)
    gate.open(["a", "b", "c"], 0.0)
    gate.arrive("a")
    assert gate.look(RESEND_SEC - 0.01, gone).resend == []
    assert gate.look(RESEND_SEC + 0.01, gone).resend == ["b", "c"]
    assert gate.look(RESEND_SEC + 0.02, gone).resend == []  # once per interval
    gate.arrive("c")
    assert gate.look(2 * RESEND_SEC + 0.01, gone).resend == ["b"]
    gate.open(["a", "b", "c"], 1.0)  # a new step starts the intervals again
    assert gate.look(1.0 + RESEND_SEC + 0.01, gone).resend == ["a", "b", "c"]


def test_time_paused_is_nobodys_lateness():
    gate = LockstepGate(TIMEOUT, 0.0)
    gate.resume(5.0)
    assert gate.opened_at is None  # nothing published yet: nothing to wait for
    answered(gate, ["a", "b"], 0.0)
    gate.open(["a", "b"], 10.0)
    gate.arrive("a")
    gate.resume(100.0)  # paused from 10.0 s to 100.0 s
    assert gate.look(101.0, gone).late == []
    assert gate.look(100.0 + TIMEOUT + 0.01, gone).late == ["b"]


@pytest.mark.parametrize("timeout", [0.5, 20.0])
def test_the_gate_waits_by_its_own_timeout(timeout):
    """A lockstep_timeout_sec longer than the alive wait is the wait for everyone."""
    gate = LockstepGate(timeout, 0.0)
    answered(gate, ["a"], 0.0)
    gate.open(["a"], 1.0)
    longest = max(timeout, ALIVE_COMMAND_WAIT_SEC)
    assert gate.look(1.0 + timeout - 0.01, alive).late == [] and gate.look(1.0 + longest - 0.01, alive).late == []
    assert gate.look(1.0 + longest + 0.01, alive).waited_for == longest

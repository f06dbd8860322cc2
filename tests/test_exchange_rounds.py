"""The neighbour exchange's round bookkeeping on its own, without DDS: when a round is
complete, which data count for it, who is missing, and what is dropped and counted."""

import numpy as np
import pytest

from choirbot.core.exchange_rounds import ExchangeMessage, ExchangeRounds


def message(sender: int, round_number: int, payload=(1.0, 2.0, 3.0), shape=(), header=()) -> ExchangeMessage:
    return ExchangeMessage(sender, -1, round_number, tuple(shape), tuple(payload), tuple(header))


def test_a_round_is_complete_only_once_every_in_neighbours_data_of_it_are_in():
    rounds = ExchangeRounds()
    rounds.open(5)
    assert not rounds.complete([1, 2]) and rounds.unanswered([1, 2]) == {1, 2}
    assert rounds.take(1, message(1, 5))
    assert not rounds.complete([1, 2]) and rounds.unanswered([1, 2]) == {2}
    assert rounds.take(2, message(2, 5, payload=(4.0, 5.0, 6.0)))
    assert rounds.complete([1, 2]) and rounds.unanswered([1, 2]) == set()
    received = rounds.close([1, 2])
    assert sorted(received) == [1, 2]
    np.testing.assert_array_equal(received[2], [4.0, 5.0, 6.0])
    assert rounds.missing == set()


def test_data_of_an_older_round_count_only_within_the_round_lag():
    rounds = ExchangeRounds()
    rounds.open(5)
    rounds.take(1, message(1, 3))
    assert not rounds.fresh(1) and not rounds.complete([1])  # lockstep: its own round's only
    rounds.round_lag = 2
    assert rounds.fresh(1) and rounds.complete([1])
    rounds.open(6)
    assert not rounds.fresh(1)


def test_data_of_a_newer_round_count_for_the_open_one():
    rounds = ExchangeRounds()
    rounds.open(5)
    rounds.take(1, message(1, 7))
    assert rounds.complete([1])


def test_only_a_neighbours_newest_data_are_kept():
    rounds = ExchangeRounds()
    rounds.open(1)
    assert rounds.take(1, message(1, 6, payload=(6.0,), header=(6,)))
    assert not rounds.take(1, message(1, 5, payload=(5.0,), header=(5,)))  # out of order
    assert not rounds.take(1, message(1, 6, payload=(0.0,), header=(0,)))  # a duplicate round
    assert rounds.header(1) == (6,)
    np.testing.assert_array_equal(rounds.close([1])[1], [6.0])


def test_a_round_opened_without_a_number_is_the_one_after_the_last():
    rounds = ExchangeRounds()
    rounds.open()
    assert rounds.round == 0
    rounds.open(7)
    rounds.open()
    assert rounds.round == 8


def test_a_neighbour_silent_for_more_than_a_round_is_missing_and_not_waited_for():
    rounds = ExchangeRounds()
    rounds.open(1)
    rounds.take(1, message(1, 1))
    assert rounds.close([1, 2]).keys() == {1}
    assert rounds.missing == {2}  # never heard
    rounds.open(2)
    rounds.take(1, message(1, 2))
    assert rounds.complete([1, 2]) and rounds.unanswered([1, 2]) == set()  # 2 is not waited for
    rounds.take(2, message(2, 2))  # it is back
    assert rounds.close([1, 2]).keys() == {1, 2}
    assert rounds.missing == set()


def test_a_neighbour_one_round_late_is_waited_for_again_an_older_one_is_not():
    rounds = ExchangeRounds()
    rounds.open(4)
    rounds.take(1, message(1, 3))  # last round's data, just arrived
    rounds.take(2, message(2, 2))
    assert rounds.close([1, 2]) == {}
    assert rounds.missing == {2}
    rounds.open(5)
    assert rounds.unanswered([1, 2]) == {1}


def test_a_round_number_far_ahead_is_implausible_once_the_agent_has_a_round():
    rounds = ExchangeRounds()
    rounds.max_round_lead = 10
    assert rounds.problem(1, message(1, 10**9)) == ""  # no round of its own yet to judge it by
    rounds.open(1)
    assert rounds.problem(1, message(1, 11)) == ""
    assert rounds.problem(1, message(1, 12)) == "round 12 is more than 10 rounds ahead of this agent's 1"


def test_implausible_data_held_before_the_first_round_are_dropped_when_it_opens():
    """Kept as the newest, data from the far future would make every true message after
    them look out of date."""
    rounds = ExchangeRounds()
    rounds.max_round_lead = 10
    rounds.take(1, message(1, 10**9))
    rounds.take(2, message(2, 1))
    rounds.open(1)
    assert rounds.unanswered([1, 2]) == {1}
    assert rounds.take(1, message(1, 1))  # not taken for older than the impostor's


def test_a_clock_gone_back_forgets_the_data_held():
    rounds = ExchangeRounds()
    rounds.open(10)
    rounds.take(1, message(1, 10))
    rounds.open(3)
    assert not rounds.fresh(1)
    assert rounds.take(1, message(1, 3))  # not taken for older than the last run's
    assert rounds.fresh(1)


@pytest.mark.parametrize(
    ("msg", "why"),
    [
        (message(2, 1), "sender 2 on agent 1's topic"),
        (message(1, 1, shape=(3,), payload=(1.0, 2.0)), "payload of 2 values for shape [3]"),
        (message(1, 1, payload=(1.0, 2.0)), "payload of shape (2,), expected (3,)"),
        (message(1, 1, payload=(1.0, float("nan"), 0.0)), "payload holds NaN or inf"),
        (message(1, 1, payload=(1.0, float("inf"), 0.0)), "payload holds NaN or inf"),
    ],
)
def test_what_is_wrong_with_a_message_is_said(msg, why):
    rounds = ExchangeRounds()
    rounds.expected_shape = (3,)
    assert rounds.problem(1, msg) == why


def test_a_payload_is_judged_by_the_owner_in_its_shape():
    rounds = ExchangeRounds()
    seen = []

    def problem(array: np.ndarray) -> str:
        seen.append(array.shape)
        return "negative" if (array < 0).any() else ""

    rounds.payload_problem = problem
    assert rounds.problem(1, message(1, 1, shape=(2, 2), payload=(1.0, 2.0, 3.0, 4.0))) == ""
    assert rounds.problem(1, message(1, 1, payload=(1.0, -2.0))) == "negative"
    assert seen == [(2, 2), (2,)]


def test_data_are_kept_in_their_shape_and_their_sender_heard():
    rounds = ExchangeRounds()
    rounds.open(1)
    assert rounds.heard == set()
    rounds.take(1, message(1, 1, shape=(3, 2), payload=range(6)))
    assert rounds.heard == {1}
    assert rounds.close([1])[1].shape == (3, 2)


def test_rejections_are_counted_by_neighbour_and_reason():
    rounds = ExchangeRounds()
    for j, reason in [(2, "invalid"), (2, "forged or altered"), (2, "invalid"), (0, "replayed")]:
        rounds.reject(j, reason)
    assert rounds.rejected == 4
    assert rounds.rejection_counts() == {
        "agent_0": {"replayed": 1},
        "agent_2": {"forged or altered": 1, "invalid": 2},
    }
    assert list(rounds.rejection_counts()) == ["agent_0", "agent_2"]

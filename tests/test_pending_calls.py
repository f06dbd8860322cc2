"""The service calls a guidance's rounds wait for, on their own, without DDS: a round
opened while an answer is waited for is kept, and opened once none is."""

from __future__ import annotations

from choirbot.guidance.calls import PendingCalls


class Future:
    def __init__(self) -> None:
        self.callbacks: list = []

    def add_done_callback(self, callback) -> None:
        self.callbacks.append(callback)

    def result(self) -> str:
        return "answer"

    def done(self) -> None:
        for callback in self.callbacks:
            callback(self)


class Client:
    def __init__(self) -> None:
        self.futures: list[Future] = []

    def service_is_ready(self) -> bool:
        return True

    def call_async(self, request) -> Future:
        self.futures.append(Future())
        return self.futures[-1]


def calls() -> tuple[PendingCalls, list]:
    events: list = []
    pending = PendingCalls(lambda what, on_reply, future: on_reply(future.result()),
                           lambda *round_args: events.append(("opened", *round_args)),
                           lambda what, waited: events.append(("given up", what)))  # fmt: skip
    return pending, events


def test_a_round_is_kept_while_an_answer_is_waited_for_and_opened_once_it_comes():
    pending, events = calls()
    assert not pending.defer(5, None) and events == []  # nothing waited for: the caller opens it
    client = Client()
    pending.call("list", client, "request", lambda answer: events.append(("answer", answer)))
    assert pending.defer(5, None) and pending.defer(6, 600)  # the later round replaces the earlier
    assert events == []
    client.futures[0].done()
    assert events == [("answer", "answer"), ("opened", 6, 600)]
    client.futures[0].done()  # answered already: nothing more
    assert len(events) == 2 and not pending.defer(7, None)


def test_a_round_kept_is_opened_once_the_wait_for_its_answer_runs_out():
    pending, events = calls()
    client = Client()
    pending.call("list", client, "request", lambda answer: events.append(("answer", answer)))
    assert pending.defer(5, 500)
    pending.poll(float("inf"))
    assert events == []
    pending.poll(-1.0)  # the wait has run out
    assert events == [("given up", "list"), ("opened", 5, 500)]
    client.futures[0].done()  # a late answer is still taken; the round is not opened again
    assert events[2:] == [("answer", "answer")]

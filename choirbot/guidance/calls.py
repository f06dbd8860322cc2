"""Service calls that a guidance's next round waits for, without blocking an executor.

A lockstep round that needs an answer (the task table's list, its answer to a task
served) is not opened until the answer is in: every agent's rounds then see the same
answers, whatever the machine's load. The wait is bounded, one deadline for the round
(calls made while it waits, from an answer, share it); a call that outlasts it no
longer holds the rounds up, and its answer, when it comes, is still taken. A call that
may be made twice (``repeatable``: a question, not a report) is made again every
:data:`RESEND_SEC` without an answer: a server that has not matched the caller's reader
yet drops its answer ("failed to send response (timeout)"), and on a loaded machine a
robot so lost its first task list and the whole team its run.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

#: Wall seconds after which a repeatable call without an answer is made again.
RESEND_SEC = 0.25


@dataclass
class _Call:
    client: Any
    request: Any
    on_reply: Callable[[Any], None]
    repeatable: bool = False
    sent_at: float | None = None  # when (monotonic) it was last sent
    waited_for: bool = True  # the rounds wait for its answer


class PendingCalls:
    """The calls a node has made and not had answered.

    :param on_reply: ``(what, call's on_reply, future)``: runs an answer's handler on
        the future's result (the owner names what it raises).
    :param on_settled: called with a deferred round's arguments (:meth:`defer`) when the
        rounds no longer wait for any answer.
    :param on_given_up: ``(what, seconds)``: a call has outlasted the round's wait.
    """

    def __init__(self, on_reply: Callable[[str, Callable[[Any], None], Any], None], on_settled: Callable[..., None],
                 on_given_up: Callable[[str, float], None]) -> None:  # fmt: skip
        self._calls: dict[str, _Call] = {}
        self._since = 0.0  # when (monotonic) the rounds began to wait
        self._deferred: tuple[Any, ...] | None = None  # the round waiting for the answers
        self._on_reply, self._on_settled, self._on_given_up = on_reply, on_settled, on_given_up

    @property
    def waiting(self) -> bool:
        """Whether the next round waits for an answer."""
        return any(call.waited_for for call in self._calls.values())

    def defer(self, *round_args: Any) -> bool:
        """Whether the next round waits for an answer; if so it is kept (in place of one
        kept before), to be opened by ``on_settled(*round_args)`` once none is waited for."""
        if not self.waiting:
            return False
        self._deferred = round_args
        return True

    def call(self, what: str, client: Any, request: Any, on_reply: Callable[[Any], None],
             repeatable: bool = False) -> None:  # fmt: skip
        """Call ``client``'s service with ``request`` once it is there (see :meth:`poll`);
        ``repeatable``: it may be made again until answered."""
        if not self.waiting:
            self._since = time.monotonic()
        self._calls[what] = _Call(client, request, on_reply, repeatable)
        self.poll(float("inf"))

    def poll(self, limit_sec: float) -> None:
        """Send the calls whose service has appeared (a repeatable one again, unanswered
        for :data:`RESEND_SEC`); once the rounds have waited more than ``limit_sec``,
        stop waiting for any."""
        now = time.monotonic()
        waited = now - self._since
        for what, call in list(self._calls.items()):
            due = call.sent_at is None or (call.repeatable and now - call.sent_at > RESEND_SEC)
            if due and call.client.service_is_ready():
                call.sent_at = now
                future = call.client.call_async(call.request)
                future.add_done_callback(lambda f, what=what: self._answered(what, f))
        if self.waiting and waited > limit_sec:
            for what, call in self._calls.items():
                if call.waited_for:
                    call.waited_for = False
                    self._on_given_up(what, waited)
            self._settle()

    def _answered(self, what: str, future: Any) -> None:
        call = self._calls.pop(what, None)
        if call is None:
            return
        self._on_reply(what, call.on_reply, future)
        if call.waited_for and not self.waiting:
            self._settle()

    def _settle(self) -> None:
        """No answer is waited for now: open the round kept, if one is."""
        if self._deferred is not None:
            deferred, self._deferred = self._deferred, None
            self._on_settled(*deferred)

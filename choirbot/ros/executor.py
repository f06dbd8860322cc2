"""A single-threaded executor that costs less per callback than rclpy's.

In a lockstep run every step is a chain of some fifty callbacks, and rclpy's
``SingleThreadedExecutor`` spent half the process's time on its own machinery: it
rebuilds the wait set from every node's entities at each wake-up and wraps each
callback in a Task. This executor rebuilds the wait set only when the executor's guard
condition says the set of entities changed (rclpy triggers it on every create and
destroy), calls callbacks directly, and waits for services only every
:data:`SERVICE_POLL_SEC`. It serves subscriptions, timers, services (so, within that
time), clients, guard conditions and QoS event handlers (a reader's liveliness: see
:data:`choirbot.ros.qos.TEAM_QOS`) with their default semantics; nodes with other
waitables (actions) need rclpy's executors. ``scripts/bench_formation.py``
measures what it buys.
"""

from __future__ import annotations

import time
from contextlib import ExitStack

from rclpy.event_handler import EventHandler
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.subscription import Subscription

#: Services join the wait set at most this often (wall seconds): a request waits at
#: most this long. Six parameter services per node, in every wake-up's wait set, cost
#: a lockstep run 4 % of its time; nothing the toolbox serves is that urgent.
SERVICE_POLL_SEC = 0.05


class LeanExecutor(SingleThreadedExecutor):
    """Drop-in for :class:`rclpy.executors.SingleThreadedExecutor` in :func:`spin` and
    :func:`spin_once` (see the module docstring)."""

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self._stack: ExitStack | None = None  # the entities' handles, held while they are in the wait set
        self._entities: tuple = ()  # per kind of entity, {handle pointer: entity}
        self._handles: tuple = ()  # per kind, the wait set's add method and the handles
        self._handles_but_services: tuple = ()
        self._services_due = 0.0  # when (monotonic) the services are next waited for
        self._wait_set = None
        self._events: list[EventHandler] = []  # QoS event handlers, waited for as subscriptions are
        #: Wall seconds spent waiting for work, summed: the rest of the time the process
        #: was at work (or wanted a core), what tells a group that cannot keep up.
        self.idle_s = 0.0

    @staticmethod
    def supports(node: Node) -> bool:
        return all(isinstance(w, EventHandler) for w in node.waitables)

    def spin(self) -> None:
        while self._context.ok() and not self._is_shutdown:
            self.spin_once()

    def spin_once(self, timeout_sec: float | None = None) -> None:
        if self._stack is None:
            self._collect()
        wait_set = self._wait_set
        wait_set.clear_entities()
        now = time.monotonic()
        with_services = now >= self._services_due
        for add, handles in self._handles if with_services else self._handles_but_services:
            for handle in handles:
                add(handle)
        for event in self._events:
            event.add_to_wait_set(wait_set)
        if with_services:
            self._services_due = now + SERVICE_POLL_SEC
        elif timeout_sec is None or timeout_sec < 0 or timeout_sec > SERVICE_POLL_SEC:
            timeout_sec = SERVICE_POLL_SEC  # back in time for the services
        before = time.monotonic()
        wait_set.wait(-1 if timeout_sec is None else int(timeout_sec * 1e9))
        self.idle_s += time.monotonic() - before
        if self._is_shutdown or not self._context.ok():
            raise ExternalShutdownException()
        subs, timers, services, clients, guards = self._entities  # by handle pointer
        ready = wait_set.get_ready_entities("guard_condition")
        if self._guard.handle.pointer in ready:
            self.release()  # entities came or went: collect them again; what is ready stays ready
            return
        for pointer in ready:
            gc = guards[pointer]
            if gc.callback is not None:
                gc.callback()
        for pointer in wait_set.get_ready_entities("timer"):
            tmr = timers[pointer]
            if tmr.handle.is_timer_ready():
                tmr.handle.call_timer()
                tmr.callback()
        for pointer in wait_set.get_ready_entities("subscription"):
            sub = subs[pointer]
            taken = sub.handle.take_message(sub.msg_type, sub.raw)
            if taken is not None:
                if sub._callback_type is Subscription.CallbackType.MessageOnly:
                    sub.callback(taken[0])
                else:
                    sub.callback(*taken)
        for pointer in wait_set.get_ready_entities("service"):
            srv = services[pointer]
            while True:  # every request waiting: services are seen every SERVICE_POLL_SEC only
                request, header = srv.handle.service_take_request(srv.srv_type.Request)
                if header is None:
                    break
                srv.send_response(srv.callback(request, srv.srv_type.Response()), header)
        for pointer in wait_set.get_ready_entities("client"):
            client = clients[pointer]
            header, response = client.handle.take_response(client.srv_type.Response)
            if header is not None:
                try:
                    future = client.get_pending_request(header.request_id.sequence_number)
                except KeyError:  # the request was cancelled
                    continue
                future.set_result(response)  # its done callbacks run now: this executor runs no tasks
        for event in self._events:
            if event.is_ready(wait_set):
                taken = event.take_data()
                if taken:
                    event.callback(taken)

    def _collect(self) -> None:
        nodes = self.get_nodes()
        for node in nodes:
            if not self.supports(node):
                raise RuntimeError(f"LeanExecutor: node {node.get_fully_qualified_name()} has waitables")
        subs = [s for n in nodes for s in n.subscriptions]
        timers = [t for n in nodes for t in n.timers]
        services = [s for n in nodes for s in n.services]
        clients = [c for n in nodes for c in n.clients]
        guards = [g for n in nodes for g in n.guards] + [self._guard, self._sigint_gc]
        self._events = [w for n in nodes for w in n.waitables]
        self._stack = ExitStack()
        for entity in (*subs, *timers, *services, *clients, *guards):
            self._stack.enter_context(entity.handle)
        for event in self._events:
            self._stack.enter_context(event)
        self._stack.enter_context(self._context.handle)
        kinds = (subs, timers, services, clients, guards)
        self._entities = tuple({e.handle.pointer: e for e in kind} for kind in kinds)
        ws = self._wait_set = _rclpy.WaitSet(
            len(subs), len(guards), len(timers), len(clients), len(services), len(self._events), self._context.handle
        )
        adds = (ws.add_subscription, ws.add_timer, ws.add_service, ws.add_client, ws.add_guard_condition)
        self._handles = tuple((add, [e.handle for e in kind]) for add, kind in zip(adds, kinds, strict=True))
        self._handles_but_services = tuple(h for h in self._handles if h[0] != ws.add_service)
        self._services_due = 0.0

    def release(self) -> None:
        """Let go of the wait set's entities now: one destroyed since is destroyed at once
        (rclpy defers it while a wait set holds it), not whenever the executor lets go."""
        if self._stack is not None:
            self._stack.close()
        self._stack, self._wait_set = None, None

    def add_node(self, node: Node) -> bool:
        self.release()
        return super().add_node(node)

    def remove_node(self, node: Node) -> None:
        self.release()
        super().remove_node(node)

    def shutdown(self, timeout_sec: float | None = None) -> bool:
        self.release()
        return super().shutdown(timeout_sec)

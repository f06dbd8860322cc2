"""A Foxglove WebSocket client for tests, as the Foxglove app is one: it speaks the SDK's
subprotocol, subscribes to the channels the server advertises, and decodes each
message by the schema its channel advertised (protobuf, through the ``protobuf``
package, or JSON)."""

from __future__ import annotations

import json
import struct
import time
from base64 import b64decode
from collections.abc import Callable, Iterable
from contextlib import ExitStack
from dataclasses import dataclass, field
from typing import Any

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

#: The subprotocol of foxglove-sdk's server (the same protocol as the older
#: ``foxglove.websocket.v1``, which it refuses with HTTP 400).
SUBPROTOCOL = "foxglove.sdk.v1"
#: Generous bounds for a busy 2-core CI machine; nothing waits for them when all goes well.
TIMEOUT = 30.0
MESSAGE_DATA = 1  # the opcode of a binary frame carrying a message


@dataclass
class Received:
    """One message: its topic, log time (ns) and content (a dict)."""

    topic: str
    log_time: int
    schema_name: str
    message: dict[str, Any]


@dataclass
class Channel:
    topic: str
    encoding: str
    schema_name: str
    decode: Callable[[bytes], dict[str, Any]] = field(repr=False)


class FoxgloveClient:
    """Connects to ``ws://127.0.0.1:PORT`` (retrying while the server comes up) and
    subscribes to ``topics`` once all are advertised; :meth:`wait` reads what arrives."""

    def __init__(self, port: int, topics: Iterable[str], timeout: float = TIMEOUT) -> None:
        self.topics, self.timeout = set(topics), timeout
        self.server_info: dict[str, Any] | None = None
        self.channels: dict[int, Channel] = {}
        self.received: list[Received] = []
        self._subscriptions: dict[int, int] = {}  # subscription id -> channel id
        self._stack = ExitStack()  # the connection, closed on exit
        deadline = time.monotonic() + timeout
        while True:
            try:
                uri = f"ws://127.0.0.1:{port}"
                self.ws = self._stack.enter_context(connect(uri, subprotocols=[SUBPROTOCOL], open_timeout=timeout))
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.1)
        assert self.ws.subprotocol == SUBPROTOCOL, self.ws.subprotocol
        while {self.channels[c].topic for c in self._subscriptions.values()} < self.topics:
            self._read(deadline)

    def __enter__(self) -> FoxgloveClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self._stack.close()

    def wait(self, counts: dict[str, int], timeout: float | None = None) -> dict[str, list[Received]]:
        """Read until each topic has at least its count of messages; return them all."""
        deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
        while True:
            got = {t: [m for m in self.received if m.topic == t] for t in counts}
            if all(len(got[t]) >= n for t, n in counts.items()):
                return got
            have = {t: len(v) for t, v in got.items()}
            try:
                self._read(deadline)
            except TimeoutError:
                raise TimeoutError(f"wanted {counts} messages, have {have}") from None
            except ConnectionClosed:
                raise ConnectionError(f"the server closed: wanted {counts} messages, have {have}") from None

    def _read(self, deadline: float) -> None:
        """One frame: the server's info, an advertisement (subscribing), or a message."""
        frame = self.ws.recv(timeout=max(0.0, deadline - time.monotonic()))
        if isinstance(frame, str):
            msg = json.loads(frame)
            if msg["op"] == "serverInfo":
                self.server_info = msg
            elif msg["op"] == "advertise":
                self._subscribe(msg["channels"])
        elif frame[0] == MESSAGE_DATA:
            sub_id, log_time = struct.unpack_from("<IQ", frame, 1)
            ch = self.channels[self._subscriptions[sub_id]]
            self.received.append(Received(ch.topic, log_time, ch.schema_name, ch.decode(bytes(frame[13:]))))

    def _subscribe(self, channels: list[dict[str, Any]]) -> None:
        new = []
        for ch in channels:
            self.channels[ch["id"]] = channel(ch)
            if ch["topic"] in self.topics:
                self._subscriptions[len(self._subscriptions) + 1] = ch["id"]
                new.append({"id": len(self._subscriptions), "channelId": ch["id"]})
        if new:
            self.ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))


def channel(ch: dict[str, Any]) -> Channel:
    """How to decode an advertised channel's messages: JSON, or protobuf by its schema."""
    if ch["encoding"] == "json":
        return Channel(ch["topic"], "json", ch["schemaName"], json.loads)
    if ch["encoding"] == "protobuf":
        pool = descriptor_pool.DescriptorPool()
        for file in descriptor_pb2.FileDescriptorSet.FromString(b64decode(ch["schema"])).file:
            pool.Add(file)
        cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(ch["schemaName"]))
        return Channel(ch["topic"], "protobuf", ch["schemaName"], lambda data: as_dict(cls.FromString(data)))
    raise ValueError(f"{ch['topic']}: no decoder for {ch['encoding']}")


def as_dict(msg: Any) -> dict[str, Any]:
    """Every field of a protobuf message, defaults included (what a panel would read)."""
    out = {}
    for f in msg.DESCRIPTOR.fields:
        value = getattr(msg, f.name)
        if f.message_type is not None:
            value = [as_dict(v) for v in value] if f.is_repeated else as_dict(value)
        elif f.is_repeated:
            value = list(value)
        out[f.name] = value
    return out


def receive(port: int, counts: dict[str, int], timeout: float = TIMEOUT) -> dict[str, list[Received]]:
    """Connect to the server at ``port``, subscribe to the topics of ``counts`` and
    return once each has that many messages (or raise ``TimeoutError``)."""
    with FoxgloveClient(port, counts, timeout) as client:
        return client.wait(counts)

"""Authenticated team messages: key files, tags, and a communicator that drops what its
team did not send, over real DDS."""

from __future__ import annotations

import hmac
import os
import threading

import numpy as np
import pytest
from choirbot_interfaces.msg import NeighborData
from conftest import spin_until
from rclpy.node import Node

from choirbot.communicator import QOS, Communicator
from choirbot.core import auth
from choirbot.core.naming import agent_namespace
from choirbot.ros import cdr

TOPIC = "/agent_2/communicator"


@pytest.fixture
def key_file(monkeypatch):
    """A team key for this test, named to communicators as the runner names it."""
    path = auth.new_key_file()
    monkeypatch.setenv(auth.KEY_FILE_VARIABLE, str(path))
    yield path
    auth.remove_key_file(path)


def message(sequence: int, payload=(1.0, 2.0, 0.0), sender: int = 2) -> bytes:
    return cdr.neighbor_data_bytes(sender, -1, 7, 10**9, (), list(payload), sequence)


def test_a_key_file_is_private_holds_a_key_and_is_named_in_errors_never_shown(tmp_path, key_file):
    assert oct(key_file.stat().st_mode & 0o777) == "0o600" and oct(key_file.parent.stat().st_mode & 0o777) == "0o700"
    key = auth.read_key_file(key_file)
    assert len(key) == 32 and auth.team_key() == key
    loose = tmp_path / "team.key"
    loose.write_text(key.hex())
    loose.chmod(0o644)
    with pytest.raises(auth.KeyFileError, match=r"may be read or written by others .*chmod 600") as err:
        auth.read_key_file(loose)
    assert key.hex() not in str(err.value)
    loose.chmod(0o600)
    assert auth.read_key_file(loose) == key
    loose.write_text("not a key")
    with pytest.raises(auth.KeyFileError, match="must hold 64 hexadecimal digits"):
        auth.read_key_file(loose)
    with pytest.raises(auth.KeyFileError, match="No such file"):
        auth.read_key_file(tmp_path / "none.key")
    assert auth.team_key({}) is None


def test_forged_altered_replayed_reordered_and_unsigned_messages_are_rejected_by_reason(key_file):
    key = auth.read_key_file(key_file)
    verifier, mac = auth.Verifier(key, TOPIC), auth.TopicMac(key, TOPIC)
    first, second = auth.sign(mac, message(10)), auth.sign(mac, message(11))
    assert first[-32:] == hmac.digest(key, TOPIC.encode() + b"\0" + first[4:-32], "sha256")  # RFC 2104's, as hmac's
    assert verifier.check(first) == "" and verifier.check(second) == ""
    assert verifier.check(second) == auth.REPLAYED  # the last one again
    assert verifier.check(first) == auth.REPLAYED
    altered = bytearray(auth.sign(mac, message(12)))
    altered[-50] ^= 1  # one bit of the payload
    assert verifier.check(bytes(altered)) == auth.FORGED
    big_endian = bytearray(auth.sign(mac, message(12)))
    big_endian[1] = 0  # the byte order is not under the tag: read big-endian, the sequence would be huge
    assert verifier.check(bytes(big_endian)) == auth.MALFORMED
    assert verifier.check(auth.sign(auth.TopicMac(os.urandom(32), TOPIC), message(13))) == auth.FORGED  # another key
    other_topic = auth.TopicMac(key, "/agent_1/communicator")
    assert verifier.check(auth.sign(other_topic, message(14))) == auth.FORGED
    assert verifier.check(message(15)) == auth.UNSIGNED_REASON
    assert verifier.check(bytes(auth.MAX_MESSAGE_BYTES + 1)) == auth.OVERSIZED
    assert verifier.check(auth.sign(mac, message(16))) == ""  # the sender's next one still gets through


def test_an_authenticated_exchange_ignores_a_rogue_under_a_neighbours_id(context, executor, key_file):
    """Agents 0 and 2 exchange; a rogue on agent 2's topic sends forged data under its
    id, a replay of agent 2's first message, and an altered copy of it: agent 0 takes
    agent 2's true data only, and counts the rest by reason."""
    owners = [Node("owner", namespace=agent_namespace(i), context=context) for i in (0, 2)]
    comms = {0: Communicator(owners[0], 0, [2], timeout_sec=10.0), 2: Communicator(owners[1], 2, [0], timeout_sec=10.0)}
    captured: list[bytes] = []
    spy = Node("spy", context=context)
    spy.create_subscription(NeighborData, TOPIC, captured.append, QOS, raw=True)
    rogue_node = Node("rogue", context=context)
    rogue = rogue_node.create_publisher(NeighborData, TOPIC, QOS)
    for node in [*owners, spy]:
        executor.add_node(node)
    try:
        exchange_with_a_rogue(executor, comms, captured, rogue)
    finally:
        for c in comms.values():
            c.destroy()
        for node in [*owners, spy]:  # and their writers, whose history a later test's readers would get
            executor.remove_node(node)
            node.destroy_node()
        rogue_node.destroy_node()


def exchange_with_a_rogue(executor, comms: dict, captured: list[bytes], rogue) -> None:
    matched = lambda: all(c.subscriber_count >= 1 for c in comms.values()) and rogue.get_subscription_count() >= 2  # noqa: E731
    spin_until(executor, matched, 10.0, "the agents and the rogue to match")

    def round_of(r: int, payload: np.ndarray) -> dict:
        results = {}

        def exchange(i: int) -> None:
            mine = payload + np.array([i, 0.0, 0.0])
            results[i] = comms[i].neighbors_exchange(mine, [2 - i], [2 - i], round_number=r)

        threads = [threading.Thread(target=exchange, args=(i,)) for i in comms]
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=10.0)
        return results

    assert round_of(1, np.array([1.0, 0.0, 0.0]))[0][2].tolist() == [3.0, 0.0, 0.0]
    spin_until(executor, lambda: captured, 5.0, "agent 2's first message")
    rogue.publish(NeighborData(sender=2, round=2, payload=[9.0, 9.0, 0.0]))  # forged, unsigned
    altered = bytearray(captured[0])
    altered[-50] ^= 1
    rogue.publish(bytes(altered))
    assert round_of(2, np.array([5.0, 0.0, 0.0]))[0][2].tolist() == [7.0, 0.0, 0.0]  # agent 2's, not the rogue's
    rogue.publish(captured[0])  # agent 2's own first message, again
    assert round_of(3, np.array([6.0, 0.0, 0.0]))[0][2].tolist() == [8.0, 0.0, 0.0]
    assert comms[0].rejection_counts() == {"agent_2": {auth.FORGED: 1, auth.REPLAYED: 1, auth.UNSIGNED_REASON: 1}}
    assert comms[2].rejected == 0


def test_in_a_group_what_stays_in_the_process_is_not_signed_and_what_crosses_is(context, executor, key_file):
    """Agents 0 and 1 share a process's exchange, agent 2 is elsewhere: 1 tells only 0
    (in memory), so its data are not signed, and 0 takes them unchecked; 0's go to 2
    too (over DDS), signed, and 2 checks them; a round completes at each."""
    from choirbot.ros.local_exchange import LocalExchange

    local = LocalExchange([0, 1], shown=[])  # a large team's: no agent's data on DDS but what another process hears
    owners = [Node("guidance", namespace=agent_namespace(i), context=context) for i in range(3)]
    hears = {0: [1, 2], 1: [0], 2: [0]}
    tells = {0: [1, 2], 1: [0], 2: [0]}
    comms = [Communicator(owners[i], i, hears[i], timeout_sec=10.0, blocking=False,
                          local=local if i < 2 else None, out_neighbors=tells[i]) for i in range(3)]  # fmt: skip
    for node in owners:
        executor.add_node(node)
    try:
        assert comms[1]._publisher is None and comms[0]._publisher is not None  # 1's data stay in the process
        assert set(comms[0]._verifiers) == {2} and set(comms[2]._verifiers) == {0}
        spin_until(executor, lambda: comms[0].subscriber_count == 1, 10.0, "agent 2 to hear 0")
        sent = []
        local.send = lambda sender, data, send=local.send: (sent.append((sender, data)), send(sender, data))
        for i, c in enumerate(comms):
            c.neighbors_send(np.array([float(i), 0.0]), tells[i], round_number=1)
        unsigned = {sender: data[-auth.TAG_BYTES :] == auth.UNSIGNED for sender, data in sent}
        assert unsigned == {0: False, 1: True}
        for i in range(3):
            spin_until(executor, lambda i=i: comms[i].round_result(hears[i], False) is not None, 10.0, f"{i}'s round")
        assert all(c.rejected == 0 for c in comms)
    finally:
        for c in comms:
            c.destroy()
        for node in owners:
            executor.remove_node(node)
            node.destroy_node()


def test_a_rehearsal_and_a_deployment_are_never_without_the_key(monkeypatch, capsys):
    from choirbot.runner.agents import main as agent
    from choirbot.runner.options import OptionError, RunOptions

    with pytest.raises(OptionError, match="a deployment's team traffic is always authenticated"):
        RunOptions(rehearsal=True, auth=False)
    monkeypatch.delenv(auth.KEY_FILE_VARIABLE, raising=False)
    with pytest.raises(SystemExit) as exit_:
        agent(["choirbot_agent", "--scenario", "x.yaml", "--id", "0", "--deployment"])
    assert exit_.value.code == 2 and "set CHOIRBOT_TEAM_KEY_FILE" in capsys.readouterr().err

"""The live Foxglove server, seen by a real WebSocket client (tests/foxglove_client.py)
speaking the SDK's subprotocol, with its messages decoded by the schemas the server
advertises."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import threading
import time
from collections.abc import Iterable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from foxglove_client import TIMEOUT, FoxgloveClient, receive

from choirbot.core.recording import STATE_COLUMNS
from choirbot.core.scenario import load_scenario
from choirbot.core.view import TeamView, team_view
from choirbot.runner.laws import resolve_law
from choirbot.runner.plan import FLAGSHIP
from choirbot.viz.foxglove_server import METRIC, POSES, SCENE, TF, FoxgloveView

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def flagship() -> tuple[Any, Any]:
    scenario = load_scenario(FLAGSHIP)
    return scenario, resolve_law(scenario)


def _view(flagship: tuple[Any, Any], t: float, shift: float = 0.0) -> TeamView:
    scenario, law = flagship
    states = np.column_stack([scenario.initial_positions[:, :2] + shift, scenario.initial_yaws + shift])
    return team_view(t, states, scenario, law.convergence, scenario.tolerance_m)


def _wait_subscribed(view: FoxgloveView, topics: Iterable[str]) -> None:
    """The server takes a subscription on its own thread: until then it drops messages."""
    deadline = time.monotonic() + TIMEOUT
    while not all(view.subscribed(t) for t in topics):
        assert time.monotonic() < deadline, f"the server saw no subscription to {topics}"
        time.sleep(0.01)


def test_a_client_receives_the_poses_and_the_metric(flagship) -> None:
    scenario, _ = flagship
    views = [_view(flagship, t, shift=0.1 * k) for k, t in enumerate((0.0, 0.1, 0.2))]
    with FoxgloveView(scenario.namespaces, port=0) as server:
        assert server.port > 0
        with FoxgloveClient(server.port, [POSES, METRIC]) as client:
            info = client.server_info
            assert info is not None and "time" in info["capabilities"]
            advertised = {c.topic: c for c in client.channels.values()}
            assert advertised.keys() >= {SCENE, POSES, TF, METRIC}
            assert advertised[POSES].schema_name == "foxglove.PosesInFrame"
            assert advertised[POSES].encoding == "protobuf"
            assert advertised[METRIC].encoding == "json"
            _wait_subscribed(server, [POSES, METRIC])
            assert not server.subscribed(SCENE)  # nobody asked: nothing built for it
            for view in views:
                server.publish(view)
            got = client.wait({POSES: len(views), METRIC: len(views)})

    for view, poses, metric in zip(views, got[POSES], got[METRIC], strict=True):
        t_ns = round(view.t * 1e9)
        assert poses.log_time == t_ns and metric.log_time == t_ns
        msg = poses.message
        assert msg["frame_id"] == "world"
        assert msg["timestamp"]["seconds"] * 10**9 + msg["timestamp"]["nanos"] == t_ns
        xy = np.array([[p["position"]["x"], p["position"]["y"]] for p in msg["poses"]])
        np.testing.assert_array_equal(xy, view.positions)
        yaws = [2 * np.arctan2(p["orientation"]["z"], p["orientation"]["w"]) for p in msg["poses"]]
        np.testing.assert_allclose(yaws, view.yaws, atol=1e-12)
        assert metric.message == {"data": view.metric, "t": view.t, "name": view.metric_name, "tol": view.tol}


def test_the_scene_draws_robots_edges_and_the_target_without_its_nan_rows(flagship) -> None:
    scenario, _ = flagship
    view = _view(flagship, 1.5)
    target = view.target.copy()
    target[2] = np.nan  # a gap in the path
    view = replace(view, target=target)
    with FoxgloveView(scenario.namespaces, port=0) as server:
        with FoxgloveClient(server.port, [SCENE, TF]) as client:
            _wait_subscribed(server, [SCENE, TF])
            server.publish(view)
            got = client.wait({SCENE: 1, TF: 1})

    entities = {e["id"]: e for e in got[SCENE][0].message["entities"]}
    robots, edges, spheres = entities["robots"], entities["edges"], entities["target"]["spheres"]
    assert all(e["frame_id"] == "world" for e in entities.values())
    centres = np.array([[c["pose"]["position"]["x"], c["pose"]["position"]["y"]] for c in robots["cylinders"]])
    np.testing.assert_array_equal(centres, view.positions)
    assert [t["text"] for t in robots["texts"]] == scenario.namespaces
    (line,) = edges["lines"]
    assert len(line["points"]) == len(line["colors"]) == 2 * len(view.edges)
    first = (line["colors"][0]["r"], line["colors"][0]["g"], line["colors"][0]["b"])
    np.testing.assert_allclose(first, view.edge_colours()[0], atol=1e-6)  # protobuf colours are doubles
    kept = np.array([[s["pose"]["position"]["x"], s["pose"]["position"]["y"]] for s in spheres])
    np.testing.assert_array_equal(kept, np.delete(target, 2, axis=0))
    transforms = got[TF][0].message["transforms"]
    assert [(f["parent_frame_id"], f["child_frame_id"]) for f in transforms] == [
        ("world", name) for name in scenario.namespaces
    ]


def test_publish_without_clients_is_harmless_and_close_frees_the_port(flagship) -> None:
    scenario, _ = flagship
    server = FoxgloveView(scenario.namespaces, port=0)
    port = server.port
    for k in range(50):
        server.publish(_view(flagship, 0.1 * k))
    assert not any(server.subscribed(t) for t in (SCENE, POSES, TF, METRIC))
    server.close()
    server.close()
    server.publish(_view(flagship, 5.0))  # after close: nothing, no error
    again = FoxgloveView(scenario.namespaces, port=port)
    try:
        assert again.port == port
    finally:
        again.close()


def test_the_layout_shows_the_servers_topics_in_the_world_frame() -> None:
    layout = json.loads((Path(__file__).resolve().parents[1] / "docs" / "foxglove-layout.json").read_text())
    assert {"configById", "globalVariables", "layout"} <= layout.keys()
    panels = layout["configById"]
    three_d = next(c for k, c in panels.items() if k.startswith("3D!"))
    assert three_d["followTf"] == three_d["fixedFrame"] == "world"
    assert three_d["topics"][SCENE]["visible"] and three_d["topics"]["/team/markers"]["visible"]
    plot = next(c for k, c in panels.items() if k.startswith("Plot!"))
    assert [p["value"] for p in plot["paths"]] == [f"{METRIC}.data"]
    assert set(_leaves(layout["layout"])) == set(panels)


def _leaves(node: Any) -> Iterable[str]:
    """The panel ids of a layout's split tree."""
    if isinstance(node, str):
        yield node
    else:
        yield from _leaves(node["first"])
        yield from _leaves(node["second"])


def test_receive_collects_from_a_server_publishing_on_its_own(flagship) -> None:
    """:func:`receive` as a test watching a run uses it: the server publishes regardless."""
    scenario, _ = flagship
    stop = threading.Event()
    with FoxgloveView(scenario.namespaces, port=0) as server:

        def run() -> None:
            k = 0
            while not stop.is_set():
                server.publish(_view(flagship, 0.1 * k))
                k += 1
                time.sleep(0.01)

        publisher = threading.Thread(target=run, daemon=True)
        publisher.start()
        try:
            got = receive(server.port, {POSES: 5, METRIC: 5, SCENE: 5})
        finally:
            stop.set()
            publisher.join(TIMEOUT)
    times = [m.log_time for m in got[METRIC]]
    assert times == sorted(times) and len(set(times)) == len(times)
    assert all(len(m.message["poses"]) == scenario.n for m in got[POSES])


@pytest.mark.slow
def test_a_client_watches_the_flagship_run_live(tmp_path) -> None:
    """``--foxglove``: what a client decodes during the run is what the run recorded,
    from its first sample (``--foxglove-wait``), paced to the wall clock (by default
    with a server), so that a client slowed by a busy machine still sees most of it."""
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-u", str(ROOT / "scripts" / "run_formation.py"), "--foxglove", "0", "--foxglove-wait",
         "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    try:
        lines = []
        for line in proc.stdout:
            lines.append(line)
            if found := re.search(r"Foxglove: open ws://localhost:(\d+) ", line):
                break
        assert found, "".join(lines)
        got = receive(int(found.group(1)), {POSES: 20, METRIC: 20})
        lines += proc.stdout.readlines()
        assert proc.wait(timeout=120) == 0, "".join(lines)
    finally:
        if proc.poll() is None:
            proc.kill()
    rows = np.loadtxt(out / "trajectories.csv", delimiter=",", skiprows=1)
    scenario, law = load_scenario(out / "scenario.yaml"), resolve_law(load_scenario(FLAGSHIP))
    for poses, metric in zip(got[POSES], got[METRIC], strict=False):
        assert poses.log_time == metric.log_time
        (row,) = rows[rows[:, 0] == poses.log_time * 1e-9]  # the sample the view was made of
        positions = row[1:].reshape(-1, len(STATE_COLUMNS))[:, :2]
        xy = [[p["position"]["x"], p["position"]["y"]] for p in poses.message["poses"]]
        np.testing.assert_array_equal(xy, positions)
        assert metric.message["data"] == law.convergence.metric(positions, scenario)
    times = [m.log_time * 1e-9 for m in got[METRIC]]
    assert times[0] == 0.0  # the run waited for the client
    assert np.all(np.diff(times) >= 0.1 - 1e-9)  # ten views per sim second at most
    assert json.loads((out / "metrics.json").read_text())["performance"]["real_time_factor"] <= 1.05
    assert any("waiting for a Foxglove client at ws://localhost:" in line for line in lines), lines
    assert got[METRIC][-1].message["data"] < got[METRIC][0].message["data"]  # converging, live

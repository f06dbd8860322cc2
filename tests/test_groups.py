"""The ``groups`` layout: G processes, each hosting a block of agents whose neighbour
data pass in memory (choirbot.ros.local_exchange), each other agent's over DDS."""

import os
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import spin_until

from choirbot.communicator import Communicator
from choirbot.core.groups import id_ranges
from choirbot.core.naming import agent_namespace
from choirbot.core.recording import positions_of
from choirbot.core.robots import SINGLE_INTEGRATOR
from choirbot.core.scenario import load_scenario, save_scenario, team_scenario
from choirbot.errors import ScenarioError
from choirbot.ros.bag import odometry_samples
from choirbot.ros.cdr import vector3_bytes
from choirbot.ros.commands import codec_for
from choirbot.ros.figures import PUBLISHED, read_figures
from choirbot.ros.group_commands import GroupCommands
from choirbot.ros.local_exchange import LocalExchange
from choirbot.ros.node import LeanNode
from choirbot.ros.qos import TEAM_QOS
from choirbot.runner import run
from choirbot.runner.events import RunEvent
from choirbot.runner.options import OptionError, RunOptions
from choirbot.runner.plan import make_plan
from choirbot.runner.rosparams import world_parameters

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "choirbot_examples" / "scenarios"


def test_agents_of_one_process_hear_each_other_in_memory_and_others_over_dds(context, executor):
    """Agents 0 and 1 share a process's exchange, agent 2 is elsewhere: 0 makes no DDS
    reader for 1, the round completes with both, and 1's destruction is its going."""
    local = LocalExchange([0, 1])
    owners = [LeanNode("guidance", namespace=agent_namespace(i), context=context) for i in range(3)]
    comms = [Communicator(owners[i], i, [j for j in range(3) if j != i], timeout_sec=10.0, blocking=False,
                          local=local if i < 2 else None) for i in range(3)]  # fmt: skip
    for node in owners:
        executor.add_node(node)
    try:
        assert set(comms[0]._subscriptions) == {2} and set(comms[2]._subscriptions) == {0, 1}
        spin_until(executor, lambda: comms[2].subscriber_count == 2, 10.0, "agent 2 to hear 0 and 1")
        for i, c in enumerate(comms):
            c.neighbors_send(np.array([float(i), 0.0]), [j for j in range(3) if j != i], round_number=1)
        spin_until(executor, lambda: comms[0].round_result([1, 2], False) is not None, 10.0, "round 1")
        comms[1].neighbors_send(np.array([1.0, 0.0]), [0, 2], round_number=2)
        comms[2].neighbors_send(np.array([2.0, 0.0]), [0, 1], round_number=2)
        comms[0].neighbors_send(np.array([0.0, 0.0]), [1, 2], round_number=2)
        spin_until(executor, lambda: comms[0].round_result([1, 2], False) is not None, 10.0, "round 2")
        assert comms[0].gone([1]) == set()
        comms[1].destroy()  # its nodes destroyed, as by a fault in its group
        assert comms[0].gone([1]) == {1}
    finally:
        for c in (comms[0], comms[2]):
            c.destroy()
        for node in owners:
            executor.remove_node(node)
            node.destroy_node()


def test_a_group_s_agents_check_their_waits_on_one_timer_of_the_exchange_s_node(context, executor):
    """Hundreds of agents' own timers woke their process thousands of times a second;
    the exchange's node has one, at the shortest period asked, and calls every agent
    still there."""
    local = LocalExchange([0, 1])
    with pytest.raises(RuntimeError, match="make the exchange's node first"):
        local.every(0, 0.1, lambda: None)
    node = local.node(context=context)
    ticks = {0: 0, 1: 0}
    local.every(0, 0.1, lambda: ticks.__setitem__(0, ticks[0] + 1))
    local.every(1, 0.02, lambda: ticks.__setitem__(1, ticks[1] + 1))
    assert [t.timer_period_ns for t in node.timers] == [20_000_000]
    executor.add_node(node)
    try:
        spin_until(executor, lambda: ticks[1] >= 3, 10.0, "three ticks")
        assert ticks[0] == ticks[1]
        local.leave(0)
        gone_at = ticks[0]
        spin_until(executor, lambda: ticks[1] >= gone_at + 3, 10.0, "three more ticks")
        assert ticks[0] == gone_at
    finally:
        executor.remove_node(node)
        node.destroy_node()


def test_a_group_s_commands_go_once_every_robot_s_is_in_or_its_wait_is_over(context, executor):
    """One message a step for the group's robots; a robot whose agent has gone is not
    waited for; one that is slow does not hold the others back past FLUSH_SEC, and its
    command goes as soon as it comes: the step's are all out then."""
    from choirbot_interfaces.msg import TeamCommand

    commands = GroupCommands(4, {0: "agent_0", 1: "agent_1", 2: "agent_2"}, codec_for(SINGLE_INTEGRATOR, "velocity"))
    local = LocalExchange([0, 1, 2], commands)
    node = local.node(context=context)
    heard: list[tuple[list[str], list[float]]] = []
    listener = LeanNode("listener", context=context)
    listener.create_subscription(TeamCommand, "/group_4/commands", lambda m: heard.append((list(m.names),
                                 list(m.values))), TEAM_QOS)  # fmt: skip
    for n in (node, listener):
        executor.add_node(n)
    send = [commands.sender(i, stamped=False) for i in range(3)]
    try:
        send[1](vector3_bytes(1.0, -1.0, 0.0))
        send[0](vector3_bytes(0.5, 0.0, 0.0))
        assert not heard and node.published[commands.topic] == 0  # agent_2's is not in yet
        send[2](vector3_bytes(2.0, 2.5, 0.0))
        spin_until(executor, lambda: len(heard) == 1, 10.0, "the group's commands")
        assert heard[0] == (["agent_1", "agent_0", "agent_2"], [1.0, -1.0, 0.5, 0.0, 2.0, 2.5])
        send[0](vector3_bytes(0.0, 0.0, 0.0))  # agent_1 is slow, agent_2 has gone
        local.leave(2)
        spin_until(executor, lambda: len(heard) == 2, 10.0, "what is in, past its wait")
        assert heard[1] == (["agent_0"], [0.0, 0.0])
        send[1](vector3_bytes(3.0, 3.0, 0.0))  # the slow one's
        spin_until(executor, lambda: len(heard) == 3, 10.0, "the slow one's, at once")
        assert heard[2] == (["agent_1"], [3.0, 3.0])
        send[0](vector3_bytes(4.0, 4.0, 0.0))  # the next step's: together again
        assert len(heard) == 3
        send[1](vector3_bytes(5.0, 5.0, 0.0))
        spin_until(executor, lambda: len(heard) == 4, 10.0, "the next step's")
        assert heard[3] == (["agent_0", "agent_1"], [4.0, 4.0, 5.0, 5.0]) and node.published[commands.topic] == 4
    finally:
        for n in (node, listener):
            executor.remove_node(n)
            n.destroy_node()


def test_a_process_s_messages_come_in_the_order_sent_and_a_closing_round_takes_only_its_own():
    """And each is read once, however many of the process's agents hear its sender."""
    taken, heard_by_1, read = [], [], []

    class Node:  # what LocalExchange asks of a node: guard conditions, triggered later
        def create_guard_condition(self, callback):
            return type("Guard", (), {"trigger": lambda self: None})()

    def reader(data: bytes) -> str:
        read.append(data)
        return data.decode()

    local = LocalExchange([0, 1, 2])
    local.join(0, {1, 2}, Node(), lambda j, parcel: taken.append((j, parcel.read(reader))))
    local.join(1, {2}, Node(), lambda j, parcel: heard_by_1.append(parcel.read(reader)))
    for j, data in ((1, b"a"), (2, b"b"), (1, b"c"), (0, b"not to itself")):
        local.send(j, data)
    local.take(0, senders={2})
    assert taken == [(2, "b")]
    local.take(0)
    local.take(1)
    assert taken == [(2, "b"), (1, "a"), (1, "c")] and heard_by_1 == ["b"]
    assert read == [b"b", b"a", b"c"]  # 2's message read once, by agent 0, for agent 1 too
    local.leave(0)
    local.send(1, b"d")
    local.take(0)
    assert len(taken) == 3 and not local.alive(0)


@pytest.mark.parametrize(
    ("options", "named"),
    [
        ({"groups": 0}, "--groups must be 1 to N = 6 (each group hosts at least one agent), got 0"),
        ({"groups": 7}, "--groups must be 1 to N = 6"),
        ({"layout": "per-agent", "groups": 2}, "--groups is the groups layout's; --layout per-agent"),
        ({"layout": "groups"}, "--layout groups needs --groups G"),
    ],
)
def test_a_group_count_that_cannot_be_is_named(options, named):
    with pytest.raises(OptionError, match=named.replace("(", r"\(").replace(")", r"\)")):
        make_plan(SCENARIOS / "hexagon.yaml", RunOptions(**options))


def test_a_large_team_runs_in_groups_one_a_core_unless_told_otherwise():
    cores = os.cpu_count() or 1
    plan = make_plan(team_scenario(30), RunOptions())
    assert plan.layout == ("groups" if cores >= 2 else "single") and len(plan.groups) == (min(cores, 30) if cores >= 2
                                                                                            else 0)  # fmt: skip
    assert make_plan(team_scenario(30), RunOptions(layout="single")).groups == ()
    assert make_plan(team_scenario(24), RunOptions()).layout == "single"  # the threshold: LARGE_TEAM


def test_a_large_team_s_robots_have_their_own_topics_where_exposed_alone():
    """Batched, a team of more than LARGE_TEAM exposes none unless told; a fault's
    report reads every agent's input, and another layout sends every robot's data on
    them: then every robot's are there (said, if the scenario named a few)."""
    assert make_plan(team_scenario(30), RunOptions(groups=2)).exposed == frozenset()
    assert make_plan(SCENARIOS / "hexagon.yaml", RunOptions(groups=2)).exposed == frozenset(range(6))
    few = team_scenario(30)
    few.expose = [17, 0]
    plan = make_plan(few, RunOptions(groups=2))
    assert plan.batches and plan.exposed == {0, 17} and not plan.warnings
    assert plan.node_parameters()["/simulator"]["exposed"] == ["agent_0", "agent_17"]
    for options, why in (({"groups": 2, "kill_agent": 3}, "a fault's report"), ({"layout": "single"}, "layout single")):
        every = make_plan(few, RunOptions(**options))
        assert every.exposed == frozenset(range(30))
        assert [w for w in every.warnings if "expose lists 2 of the 30 robots" in w and why in w], every.warnings
    few.expose = [30]
    with pytest.raises(ScenarioError, match=re.escape("expose holds [30], not agent ids (0..29): no such robot")):
        make_plan(few, RunOptions(groups=2))


@pytest.mark.parametrize(("name", "world"), [("task_assignment", {"/simulator", "/task_table"}),
                                             ("octahedron", {"/simulator"})])  # fmt: skip
def test_an_agent_host_is_given_the_world_s_parameters_alone(name, world):
    """rcl hands each node a process makes every parameter of its --params-file: the
    agents' hosts compute their agents' own, and read the world's nodes' from a file."""
    plan = make_plan(SCENARIOS / f"{name}.yaml", RunOptions())
    params = plan.node_parameters()
    assert set(world_parameters(params, plan.scenario)) == world
    assert all(node.split("/")[1] in plan.scenario.namespaces for node in set(params) - world)


def test_groups_are_blocks_of_contiguous_agents():
    plan = make_plan(SCENARIOS / "hexagon.yaml", RunOptions(groups=4))
    assert plan.layout == "groups" and plan.groups == ((0, 1), (2, 3), (4,), (5,))
    assert [plan.group_of(i) for i in range(6)] == [0, 0, 1, 1, 2, 3]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["hexagon", "containment", "bearing_formation", "task_assignment"])
def test_groups_run_to_the_last_bit_as_a_single_process_does(tmp_path, name):
    """And so with robot 0's odometry and commands alone on their own topics (G = 3:
    ``expose``), the others' going with their groups' only; the flagship's recorded
    then (a recorder is a process more: once is enough), the bag's trajectories (from
    the team's states, the hidden robots having no odometry) are the run's."""
    runs, exposed = {}, load_scenario(SCENARIOS / f"{name}.yaml")
    exposed.expose = [0]
    bag = tmp_path / "run.mcap" if name == "hexagon" else None
    for layout, groups in (("single", None), ("groups", 2), ("groups", 3)):
        out = tmp_path / f"{layout}{groups}"
        scenario = exposed if groups == 3 else SCENARIOS / f"{name}.yaml"
        result = run(scenario, out=out, plots=False, layout=layout, groups=groups, record=bag if groups == 3 else None)
        assert result.succeeded, (layout, groups)
        runs[layout, groups] = (out / "trajectories.csv").read_bytes()
        if groups:
            assert result.metrics["processes"] == 2 + groups  # the runner, the simulator, the groups
    assert runs["single", None] == runs["groups", 2] == runs["groups", 3]
    if bag is not None:
        assert result.metrics["recording"]["lost"] == 0 and "/team/state" in result.metrics["recording"]["topics"]
        times, states = odometry_samples(bag, exposed.namespaces, exposed.rate_hz, holonomic=exposed.model.holonomic)
        k = int(np.flatnonzero(np.isclose(times, result.metrics["sim_time_s"]))[0])
        np.testing.assert_array_equal(positions_of(states, exposed.model.dims)[k], result.metrics["final_positions_m"])
    command = exposed.model.command_topic
    published = read_figures(tmp_path / "groups3" / "logs" / "figures")[PUBLISHED]
    for topic in ("odom", command):
        assert [t for t in published if t.endswith(f"/{topic}")] == [f"/{exposed.robots[0]}/{topic}"], topic
    group = {int(i): g for g, block in enumerate(np.array_split(np.arange(exposed.n), 3)) for i in block}
    heard_elsewhere = {i for i in range(exposed.n) if any(group[j] != group[i] for j in exposed.neighbors(i)[1])}
    wire = sorted(t for t in published if t.split("/")[-1] in ("communicator", "optimization"))
    assert wire == sorted(f"/agent_{i}/{wire[0].split('/')[-1]}" for i in heard_elsewhere | {0})


@pytest.mark.slow
def test_an_agent_killed_in_its_group_is_gone_its_neighbours_hold_and_its_group_goes_on(tmp_path):
    """Agent 1's nodes destroyed inside group 0 (agents 0-2): its neighbours in the
    group (0, 2: in memory) and in the other (4: over DDS) hold at once; the rest go on."""
    result = run(SCENARIOS / "hexagon.yaml", out=tmp_path / "run", plots=False, groups=2, kill_agent=1, at=2.0,
                 duration=6.0)  # fmt: skip
    fault = result.metrics["fault"]
    assert result.complete and fault["killed"] == "agent_1"
    assert {ns: n["held"] for ns, n in fault["neighbors"].items()} == {"agent_0": True, "agent_2": True,
                                                                       "agent_4": True}  # fmt: skip
    assert all(n["held_after_s"] < 0.5 for n in fault["neighbors"].values())
    assert fault["others"] == {"agent_3": {"kept_going": True}, "agent_5": {"kept_going": True}}


def test_a_group_s_agents_are_named_as_runs_of_ids():
    assert id_ranges(range(500)) == "0-499"
    assert id_ranges([20, 3, 0, 1, 2, 30, 31, 9]) == "0-3, 9, 20, 30-31"


@pytest.mark.slow
def test_the_busiest_group_is_named_with_its_share_of_the_stepping_time(tmp_path):
    """Five of the flagship's six agents in group 1, one in group 0: group 1 does five
    times the work a step, and the report says it was the busier, by how much."""
    path, notes = tmp_path / "uneven.yaml", []
    path.write_text(yaml.safe_dump({**yaml.safe_load((SCENARIOS / "hexagon.yaml").read_text()),
                                    "groups": [[0], [1, 2, 3, 4, 5]]}))  # fmt: skip

    def note(event: RunEvent) -> None:
        if event.kind == "note":
            notes.append(event.message)

    result = run(path, out=tmp_path / "run", plots=False, duration=3.0, on_event=note)
    groups = result.metrics["performance"]["groups"]
    assert [(name, g["agents"]) for name, g in groups.items()] == [("group_0", "0"), ("group_1", "1-5")]
    assert 0 < groups["group_0"]["busy_share"] < groups["group_1"]["busy_share"] <= 1, groups
    assert all(g["stepping_wall_s"] > 0 for g in groups.values())
    assert [n for n in notes if n.startswith("the busiest group")] == [
        f"the busiest group: group_1 (agents 1-5), at work {groups['group_1']['busy_share']:.0%} of its stepping's "
        f"wall time (group_0: {groups['group_0']['busy_share']:.0%})"
    ]


@pytest.mark.slow
def test_a_group_s_process_that_dies_is_named_with_the_agents_it_hosted(tmp_path):
    out, killed = tmp_path / "run", []

    def kill_group_1(event: RunEvent) -> None:
        if event.kind == "progress" and event.data["t"] >= 0.5 and not killed:
            pattern = f"--scenario {out}/scenario.yaml --id 3 --id 4 --id 5 --in-memory"
            pid = subprocess.run(["pgrep", "-f", "--", pattern], capture_output=True, text=True).stdout.split()
            assert len(pid) == 1, pid
            subprocess.run(["kill", "-KILL", pid[0]], check=True)
            killed.append(pid[0])

    result = run(SCENARIOS / "hexagon.yaml", out=out, plots=False, groups=2, on_event=kill_group_1)
    assert killed and not result.succeeded and not result.complete
    assert result.end_reason == ("group_1's process (hosting agent_3, agent_4, agent_5) was killed (SIGKILL), "
                                 "not by the runner")  # fmt: skip


@pytest.mark.parametrize(
    ("groups", "named"),
    [
        ([[0, 1, 2], [3, 4]], "groups: agent 5 is in no group"),
        ([[0, 1, 2], [2, 3, 4, 5]], "groups: agent 2 is in group 0 and in group 1"),
        ([[0, 1, 2, 3, 4, 5], []], "groups[1] is empty: a group hosts at least one agent"),
        ([[0, 1, 2], [3, 4, 6]], "groups[1] holds 6, not an agent id (0..5)"),
        ([[0, 1, 2]], "groups: agents 3, 4, 5 are in no group"),
        (0, "groups must be 1 to N = 6"),
        ("two", "groups must be a number of groups or a list of groups"),
    ],
)
def test_a_scenario_s_groups_that_do_not_partition_the_team_are_named(tmp_path, groups, named):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({**yaml.safe_load((SCENARIOS / "hexagon.yaml").read_text()), "groups": groups}))
    with pytest.raises(ScenarioError, match=re.escape(f"{path}: {named}")):
        load_scenario(path)


def test_a_scenario_s_groups_are_the_run_s_and_are_saved(tmp_path):
    path = tmp_path / "split.yaml"
    path.write_text(yaml.safe_dump({**yaml.safe_load((SCENARIOS / "hexagon.yaml").read_text()),
                                    "groups": [[0, 2, 4], [1, 3, 5]]}))  # fmt: skip
    plan = make_plan(path, RunOptions())
    assert (plan.layout, plan.groups) == ("groups", ((0, 2, 4), (1, 3, 5)))
    assert make_plan(path, RunOptions(groups=3)).groups == ((0, 1), (2, 3), (4, 5))  # the option wins
    assert make_plan(path, RunOptions(layout="single")).groups == ()
    asked = make_plan(path, RunOptions(layout="groups", rehearsal=True))  # asked for: a rehearsal's too
    assert (asked.layout, asked.groups) == ("groups", ((0, 2, 4), (1, 3, 5)))
    assert make_plan(path, RunOptions(rehearsal=True)).layout == "per-agent"  # not asked for: a rehearsal's own
    save_scenario(plan.scenario, tmp_path / "saved.yaml")
    assert load_scenario(tmp_path / "saved.yaml").groups == [[0, 2, 4], [1, 3, 5]]


@pytest.mark.slow
def test_a_partition_across_the_graph_runs_as_a_single_process_does(tmp_path):
    """Every edge of the flagship's graph but none crosses from one group to the other
    (even ids, odd ids): the exchange goes over DDS, the same to the last bit."""
    path = tmp_path / "split.yaml"
    path.write_text(yaml.safe_dump({**yaml.safe_load((SCENARIOS / "hexagon.yaml").read_text()),
                                    "groups": [[0, 2, 4], [1, 3, 5]]}))  # fmt: skip
    split = run(path, out=tmp_path / "split", plots=False)
    whole = run(SCENARIOS / "hexagon.yaml", out=tmp_path / "single", plots=False, layout="single")
    assert split.succeeded and whole.succeeded and split.metrics["layout"] == "groups"
    trajectories = [(tmp_path / name / "trajectories.csv").read_bytes() for name in ("split", "single")]
    assert trajectories[0] == trajectories[1]

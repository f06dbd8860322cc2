"""``choirbot_agent``: start agents of a scenario, on any machine of the team.

    choirbot_agent --scenario FILE --id 3 [--id 4 ...] [--ros-args ...]

builds each agent's guidance (and controller, if its robot needs one, and safety
filter, if the scenario asks for one) from the
classes and parameters the scenario names, computed as the runner computes them
(:mod:`choirbot.runner.parameters`), and spins them all in one executor, in lockstep,
or with ``--deployment`` as on real robots (timers on wall time).
The runner starts its agents this way in every layout: ``--node guidance`` (or
``controller``, ``safety``) starts only that node of each agent (the ``per-node`` layout);
``--with-simulator`` also hosts the simulator in this process (the ``single``
layout), with the watchdogs of the robots, if the scenario has them: they are the
robots' nodes, not the agents'; on a real robot, ``--node watchdog`` starts its own.
``--in-memory`` (the ``groups`` layout) makes the agents it starts exchange their
neighbour data in memory (:mod:`choirbot.ros.local_exchange`), each other agent's over
DDS; ``--batch G`` also sends their robots' commands together, as group G's, and
gives their nodes their robots' states from the group's
(:mod:`choirbot.ros.group_commands`, :mod:`choirbot.ros.group_states`); ``--expose
IDS`` (comma-separated agent ids, none if empty) names those among them whose robots'
commands also go on their own topics, and whose neighbour data go on DDS though only
agents of this process hear them (by default all).
``--doomed-agent ID`` names an agent whose nodes it destroys on SIGUSR1 (the runner's
``--kill-agent`` in that layout). It ends when its run ends
(:mod:`choirbot.ros.run_end`), with exit code 0 when the run succeeded and 1 otherwise,
or on SIGINT or SIGTERM. A ``--params-file`` among the
ROS arguments adds to the parameters (the simulator's, QoS overrides).
"""

from __future__ import annotations

import argparse
import os
import sys
from functools import partial

from rclpy.parameter import Parameter
from rclpy.utilities import remove_ros_args

from choirbot.core.auth import KEY_FILE_VARIABLE
from choirbot.core.naming import agent_namespace
from choirbot.core.pipeline import ROLES  # an agent's nodes, and (last) the node that runs on its robot
from choirbot.core.references import resolved
from choirbot.core.scenario import load_scenario
from choirbot.errors import ChoirbotError
from choirbot.ros.commands import codec_for
from choirbot.ros.group_commands import CommandBatch, GroupCommands
from choirbot.ros.group_states import GroupStates
from choirbot.ros.local_exchange import LocalExchange
from choirbot.ros.spin import NodeFactory, run_nodes
from choirbot.runner.laws import resolve_law
from choirbot.runner.options import agent_ids
from choirbot.runner.parameters import agent_pipeline, node_parameters, remappings


def agent_nodes(args: argparse.Namespace) -> tuple[list[NodeFactory], list[int]]:
    """The requested nodes of each requested agent, plus the simulator if asked; and the
    indices of the doomed agent's nodes (see :func:`choirbot.ros.spin.run_nodes`)."""
    scenario = load_scenario(args.scenario, side=args.L, seed=args.seed)
    law = resolve_law(scenario)
    params = node_parameters(scenario, law, deployment=args.deployment)
    if len(set(args.id)) != len(args.id):
        raise ChoirbotError(f"--id lists an agent twice: {args.id}; each agent must run once")
    if args.doomed_agent is not None and args.doomed_agent not in args.id:
        raise ChoirbotError(f"--doomed-agent {args.doomed_agent} is not one of the agents started here ({args.id})")
    nodes: list[NodeFactory] = []
    if args.with_simulator:
        from sim_bridge.simulator import Simulator

        nodes.append(Simulator)
        if scenario.tasks is not None:  # the tasks are the world's
            from choirbot.guidance.task_table import TaskTableNode

            nodes.append(TaskTableNode)
    doomed: list[int] = []
    # --in-memory (the groups layout): the agents started here hear each other in memory
    commands = states = None
    if args.batch is not None:  # their robots' commands and states go as group G's
        robots = {i: scenario.robot_name(i) for i in args.id}
        commands = GroupCommands(args.batch, robots, codec_for(scenario.model, scenario.model.command_topic))
        states = GroupStates(args.batch, robots)
    exposed = None if args.expose is None else frozenset(args.expose)
    exchange = {"exchange": LocalExchange(args.id, commands, states, shown=exposed)} if args.in_memory else {}
    if exchange:
        nodes.append(exchange["exchange"].node)  # before its agents: they share its timer
    last = agent_pipeline(scenario, law).last.role  # the stage that commands the robot
    classes = {"guidance": partial(law.guidance, scenario.rate_hz, **exchange), "controller": law.controller}
    if scenario.safety is not None:
        from choirbot.safety import SafetyFilter

        classes["safety"] = SafetyFilter
    if scenario.watchdog_s is not None:  # the model's (the scenario refuses a model without one)
        classes["watchdog"] = resolved(scenario.model.watchdog)
    roles = ROLES[:-1] + (("watchdog",) if args.with_simulator else ())
    for i in args.id:
        if not 0 <= i < scenario.n:
            raise ChoirbotError(f"--id {i} is not an agent of {args.scenario} (0..{scenario.n - 1})")
        ns, remaps = agent_namespace(i), remappings(scenario, law, i)
        for role in roles if args.node is None else (args.node,):
            if classes.get(role) is None:
                continue  # a robot that takes the guidance's input itself, or no safety filter or watchdog
            overrides = [Parameter(k, value=v) for k, v in params[f"/{ns}/{role}"].items()]
            if i == args.doomed_agent:
                doomed.append(len(nodes))
            rules = [arg for rule in remaps.get(role, []) for arg in ("-r", rule)]
            # where the node's pose comes from, and (the last) where its commands go too
            odom = f"/{scenario.robot_name(i)}/odom"
            wiring = {} if role == "watchdog" else {"pos_handler": "odom", "pos_topic": odom}
            if states is not None and role in ("controller", "safety"):  # the guidance's come with its exchange
                wiring["states"] = states
            if commands is not None and role == last:
                wiring["command_batch"] = CommandBatch(commands, i, own_topic=exposed is None or i in exposed)
            nodes.append(partial(classes[role], **wiring, namespace=ns, parameter_overrides=overrides,
                                 cli_args=["--ros-args", *rules] if rules else None))  # fmt: skip
    if not nodes:
        raise ChoirbotError(f"nothing to start: a {scenario.robot} has no {args.node}")
    return nodes, doomed


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv if argv is None else argv
    parser = argparse.ArgumentParser(prog="choirbot_agent", description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", required=True, help="scenario file (YAML): the agents' classes and parameters")
    parser.add_argument("--id", type=int, action="append", default=[], help="agent id to start (repeatable)")
    parser.add_argument("--node", choices=ROLES, help="start only this node of each agent")
    parser.add_argument("--L", type=float, help="override the scenario's hexagon side (m)")
    parser.add_argument("--seed", type=int, help="override the scenario's start perturbation seed")
    parser.add_argument("--with-simulator", action="store_true", help="host the simulator in this process too")
    parser.add_argument(
        "--deployment",
        action="store_true",
        help="as on real robots: timers on wall time, not lockstep; odometry from the scenario's start poses",
    )
    parser.add_argument(
        "--no-auth", action="store_true", help="with --deployment: no team key (nothing signed, nothing checked)"
    )
    parser.add_argument(
        "--doomed-agent", type=int, metavar="ID", help="destroy this agent's nodes on SIGUSR1 (fault injection)"
    )
    parser.add_argument("--in-memory", action="store_true",
                        help="the agents started here hear each other in memory (the groups layout)")  # fmt: skip
    parser.add_argument("--batch", type=int, metavar="G",
                        help="with --in-memory: their robots' commands and states go as group G's")  # fmt: skip
    parser.add_argument("--expose", type=agent_ids, metavar="IDS",
                        help="with --batch: the agents whose robots' commands also go on their own topics")  # fmt: skip
    args = parser.parse_args(remove_ros_args(argv)[1:])
    if not args.id and not args.with_simulator:
        parser.error("give at least one --id (or --with-simulator)")
    if args.batch is not None and not args.in_memory:
        parser.error("--batch is the groups layout's: give --in-memory too")
    if args.deployment and not args.no_auth and not os.environ.get(KEY_FILE_VARIABLE):
        parser.error(f"--deployment: a deployment's team traffic is authenticated: set {KEY_FILE_VARIABLE} to the "
                     "team's key file (docs/faults.md#authenticated-team-messages), or give --no-auth")  # fmt: skip
    try:
        nodes, doomed = agent_nodes(args)
    except ChoirbotError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return run_nodes(nodes, argv, doomed=doomed, until_run_ends=True)


if __name__ == "__main__":
    sys.exit(main())

"""``choirbot_formationcontrol_agent``: one or more agents' guidance and controller.

Two ways to start it:

- as a ROS node process: ``--ros-args -r __ns:=/agent_i --params-file FILE`` (both nodes
  read their sections, ``/agent_i/guidance`` and ``/agent_i/controller``);
- from a scenario file, on any machine of the team:
  ``--scenario FILE --id 3 [--id 4 ...]`` (parameters computed from the scenario, as the
  orchestrator does; one executor carries them all, in lockstep). ``--with-simulator``
  also hosts the simulator in this process (the ``single`` layout), and ``--doomed-agent
  ID`` names an agent whose nodes it destroys on SIGUSR1 (the orchestrator's
  ``--kill-agent`` in that layout).
"""

from __future__ import annotations

import argparse
import sys
from functools import partial

from rclpy.parameter import Parameter
from rclpy.utilities import remove_ros_args

from choirbot.core.scenario import load_scenario
from choirbot.errors import ChoirbotError
from choirbot.ros.spin import NodeFactory, run_nodes

from . import make_controller, make_guidance
from .parameters import node_parameters


def scenario_nodes(args: argparse.Namespace) -> tuple[list[NodeFactory], list[int]]:
    """Guidance and controller of each requested agent, plus the simulator if asked; all
    in lockstep, so one executor carries them all. Also the indices of the doomed
    agent's nodes (see :func:`choirbot.ros.spin.run_nodes`)."""
    scenario = load_scenario(args.scenario, side=args.L, seed=args.seed)
    params = node_parameters(scenario)
    nodes: list[NodeFactory] = []
    doomed: list[int] = []
    if args.doomed_agent is not None and args.doomed_agent not in args.id:
        raise ChoirbotError(f"--doomed-agent {args.doomed_agent} is not one of the agents started here ({args.id})")
    if args.with_simulator:
        from sim_bridge.simulator import Simulator

        nodes.append(Simulator)
    if len(set(args.id)) != len(args.id):
        raise ChoirbotError(f"--id lists an agent twice: {args.id}; each agent must run once")
    for i in args.id:
        if not 0 <= i < scenario.n:
            raise ChoirbotError(f"--id {i} is not an agent of {args.scenario} (0..{scenario.n - 1})")
        ns = scenario.namespaces[i]
        for make, node in ((make_guidance, "guidance"), (make_controller, "controller")):
            overrides = [Parameter(k, value=v) for k, v in params[f"/{ns}/{node}"].items()]
            if i == args.doomed_agent:
                doomed.append(len(nodes))
            nodes.append(partial(make, namespace=ns, parameter_overrides=overrides))
    return nodes, doomed


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv if argv is None else argv
    parser = argparse.ArgumentParser(prog="choirbot_formationcontrol_agent", description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", help="scenario file (YAML) to take the agents' parameters from")
    parser.add_argument("--id", type=int, action="append", default=[], help="agent id to start (repeatable)")
    parser.add_argument("--L", type=float, help="override the scenario's hexagon side (m)")
    parser.add_argument("--seed", type=int, help="override the scenario's start perturbation seed")
    parser.add_argument("--with-simulator", action="store_true", help="host the simulator in this process too")
    parser.add_argument(
        "--doomed-agent", type=int, metavar="ID", help="destroy this agent's nodes on SIGUSR1 (fault injection)"
    )
    args = parser.parse_args(remove_ros_args(argv)[1:])
    if args.scenario is None:
        if args.id or args.with_simulator or args.doomed_agent is not None:
            parser.error("--id, --with-simulator and --doomed-agent need --scenario")
        return run_nodes([make_guidance, make_controller], argv)
    if not args.id and not args.with_simulator:
        parser.error("give at least one --id (or --with-simulator)")
    try:
        nodes, doomed = scenario_nodes(args)
    except ChoirbotError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return run_nodes(nodes, argv, doomed=doomed)


if __name__ == "__main__":
    sys.exit(main())

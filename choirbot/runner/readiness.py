"""When a run may start: every agent's topics have the publishers and subscribers it
needs, as the runner's own node sees the graph.

Discovery is pairwise, so the runner waits for what it can see (each endpoint's
counterpart, and the watchers' subscriptions), and the recorder says itself when it has
matched every publisher (:mod:`choirbot.ros.figures`).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence

from rclpy.node import Node

from choirbot.core.naming import agent_namespace
from choirbot.ros.pose import TEAM_STATE_TOPIC
from choirbot.runner.monitor import TeamMonitor
from choirbot.runner.plan import Plan
from choirbot.viz.markers import MARKERS_TOPIC


class GraphReadiness:
    """Whether the run may start (:meth:`complete`), looked at again and again as the
    team comes up. An agent found linked is not looked at again: endpoints only come
    during a start-up (a process that fails is the supervisor's), and each look at every
    agent was a dozen graph queries an agent, each through the whole graph, so that a
    team of 10,000's looks grew with the square of the team."""

    def __init__(self, plan: Plan, monitor: TeamMonitor, *, viewer: bool, recorded: Sequence[str] = ()) -> None:
        self.plan, self.monitor, self.viewer, self.recorded = plan, monitor, viewer, recorded
        self._waiting = deque(range(plan.scenario.n))  # the agents not found linked yet, in order

    def complete(self) -> bool:
        """Every agent's topics are linked, and each group's commands and states (once a
        group, not once an agent); the team state (what the monitor records) is
        published; the window (``viewer``) draws the markers, and nothing is published
        before the recorder listens to every ``recorded`` topic."""
        plan, monitor, waiting = self.plan, self.monitor, self._waiting
        while waiting and _agent_linked(plan, monitor, waiting[0]):
            waiting.popleft()
        return (
            not waiting
            and all(linked(monitor, topic) for topic in plan.group_topics)  # the groups' commands and states
            and (plan.rehearsal or monitor.count_publishers(TEAM_STATE_TOPIC) >= 1)
            and (not self.viewer or heard_by(monitor, MARKERS_TOPIC, "viewer"))  # the run starts in view
            and all(heard_by(monitor, topic, "bag_recorder") for topic in self.recorded)
        )


def _agent_linked(plan: Plan, m: TeamMonitor, i: int) -> bool:
    scenario, model = plan.scenario, plan.scenario.model
    ns, robot = agent_namespace(i), scenario.robot_name(i)
    controller = int(plan.law.controller is not None)
    _, out_neigh = scenario.neighbors(i)
    group = plan.group_of(i)  # its group's agents hear it in memory (groups): the others over DDS
    remote = [j for j in out_neigh if group is None or plan.group_of(j) != group]
    # the guidance, (the controller,) and in a rehearsal this monitor
    pose_topic = m.pose_topic(robot) if plan.rehearsal else f"/{robot}/odom"
    command = f"/{robot}/{model.command_topic}"  # the robot's
    pipeline = plan.pipeline
    nominal = f"/{ns}/{pipeline.input_of('safety')}"  # with a safety filter, what it filters
    batched = plan.batches  # the robot's commands and state go with its group's (complete() checks those)
    own = i in plan.exposed  # its odometry and command on its own topics too
    takes_input = controller or not batched  # the controller, or the robot itself
    return not (
        m.count_publishers(f"/{robot}/odom") < own  # the robot, spawned with the world
        # the guidance and the controller (but with their group's states), this monitor (rehearsal)
        or m.count_subscribers(pose_topic) < (not batched) * (1 + controller) + plan.rehearsal
        # the guidance, unless that is the robot's command, and the robot's is its group's alone
        or m.count_publishers(f"/{ns}/{scenario.input}") < (own or controller)
        # the controller or the robot itself (and this monitor)
        or m.count_subscribers(f"/{ns}/{scenario.input}") < takes_input + bool(m.records_inputs)
        or (controller and not batched and not linked(m, command))
        or m.count_subscribers(plan.law.guidance.wire.topic(i)) < len(remote)
        or (scenario.safety is not None and not linked(m, nominal, f"/{robot}/sensed_robots"))
        or (scenario.watchdog_s is not None and not linked(m, f"/{ns}/{pipeline.input_of('watchdog')}"))
    )


def linked(node: Node, *topics: str) -> bool:
    """Each topic has a publisher and a subscriber."""
    return all(node.count_publishers(t) >= 1 and node.count_subscribers(t) >= 1 for t in topics)


def heard_by(node: Node, topic: str, node_name: str) -> bool:
    """Whether node ``node_name`` subscribes to ``topic``."""
    return any(i.node_name == node_name for i in node.get_subscriptions_info_by_topic(topic))

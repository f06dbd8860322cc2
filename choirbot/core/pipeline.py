"""An agent's pipeline: the stages its commands pass through on their way to its robot,
composed once from its robot model and its scenario.

An agent computes its law's input in its guidance; a robot whose command is something
else turns it into that in its controller; a safety filter keeps the command clear of
the others, on the robot's command or (a flyer's) on the law's input before the
controller; a watchdog on the robot stops it when the commands stop. Each stage takes
the one before's output and gives the next its own: every stage but the last gives
its output signed, to another stage of the agent (:mod:`choirbot.ros.signed`), and
the last gives the robot its standard command. This value says which stages there
are, in which order, on which topics, and which outputs are signed; the runner's
parameters and remappings, its readiness checks and its recording read it, so that
none of them works it out again.
"""

from __future__ import annotations

from dataclasses import dataclass

from choirbot.core.robots.model import NOMINAL_SUFFIX, WATCHED_SUFFIX, RobotModel

#: The stages an agent may have, in the order their commands pass through, but for a
#: safety filter before the controller (a flyer's: :attr:`RobotModel.filters_input`).
ROLES = ("guidance", "controller", "safety", "watchdog")


@dataclass(frozen=True)
class Stage:
    """One stage: its node's ``role``, the topic it publishes on as its node names it
    (``gives``: its own), where that goes (``to``: the next stage's input, or the
    robot's command), and whether it goes signed, to another stage."""

    role: str
    gives: str
    to: str
    signed: bool

    @property
    def remapped(self) -> bool:
        return self.to != self.gives


@dataclass(frozen=True)
class AgentPipeline:
    """An agent's stages, in the order its commands pass through them (see the module
    docstring); topics in the agent's namespace."""

    stages: tuple[Stage, ...]
    command_topic: str  # what the robot takes

    @classmethod
    def of(cls, model: RobotModel, law_input: str, *, controller: bool, safety: bool,
           watchdog: bool) -> AgentPipeline:  # fmt: skip
        """The pipeline of an agent whose law computes ``law_input`` for a ``model``
        robot, with (or without) a controller, a safety filter and a watchdog."""
        gives = {"guidance": law_input, "controller": model.command_topic,
                 "safety": model.filtered_topic(law_input), "watchdog": model.command_topic}  # fmt: skip
        roles = ["guidance"] + (["controller"] if controller else [])
        if safety:  # after the node that gives what it filters
            upstream = "controller" if controller and not model.filters_input else "guidance"
            roles.insert(roles.index(upstream) + 1, "safety")
        if watchdog:
            roles.append("watchdog")
        stages = []
        for role, after in zip(roles, [*roles[1:], None], strict=True):
            to = gives[role]
            if after == "safety":
                to += NOMINAL_SUFFIX
            elif after == "watchdog":
                to += WATCHED_SUFFIX
            stages.append(Stage(role, gives[role], to, signed=after is not None and role != "watchdog"))
        return cls(tuple(stages), model.command_topic)

    @property
    def roles(self) -> tuple[str, ...]:
        return tuple(s.role for s in self.stages)

    @property
    def last(self) -> Stage:
        """The stage that commands the robot."""
        return self.stages[-1]

    def stage(self, role: str) -> Stage | None:
        return next((s for s in self.stages if s.role == role), None)

    def input_of(self, role: str) -> str | None:
        """The topic ``role``'s stage takes its input on (None: the guidance, or no such stage)."""
        k = self.roles.index(role) if role in self.roles else 0
        return self.stages[k - 1].to if k > 0 else None

    def remaps(self, agent_namespace: str, robot_namespace: str, stop_services: tuple[str, ...] = ()) -> dict:
        """The ROS remapping rules of each stage's node, by role: each output to where it
        goes; a robot outside its agent's namespace (a Crazyflie's ``cf0``) gets its
        command, what it senses and (behind a watchdog) its stop services on its own."""
        rules: dict[str, list[str]] = {}
        for s in self.stages:
            if s.remapped:
                rules.setdefault(s.role, []).append(f"{s.gives}:={s.to}")
        if robot_namespace != agent_namespace:
            services = stop_services if self.last.role == "watchdog" else ()
            rules.setdefault(self.last.role, []).extend(
                f"{name}:=/{robot_namespace}/{name}" for name in (self.command_topic, *services)
            )
            if self.stage("safety") is not None:  # what the robot senses
                rules.setdefault("safety", []).append(f"sensed_robots:=/{robot_namespace}/sensed_robots")
        return rules

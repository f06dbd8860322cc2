"""The runner's options as the user gives them, by the command line's names (``tol`` is
``--tol``): :class:`RunOptions` checks each on its own as it is made; what depends on the
scenario too is :func:`choirbot.runner.plan.make_plan`'s."""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from choirbot.errors import ChoirbotError

LAYOUTS = ("single", "per-agent", "per-node", "groups")
STARTUP_TIMEOUT_SEC = 60.0
#: The longest ``stop_for`` (wall s): a run whose sim time stands still for
#: ``STALL_SEC`` (15 s) is stuck, and a stopped team's (``single``) does.
MAX_STOP_S = 10.0


class OptionError(ChoirbotError, ValueError):
    """Raised when a runner option, or a combination of them, cannot be run."""


def real_time_factor(value: str | float) -> float:
    """``rtf``: 'max' is 0 (no cap), as the simulator's ``real_time_factor`` takes it,
    else a positive number of sim seconds per wall second.

    :raises OptionError: for anything else.
    """
    if value == "max":
        return 0.0
    try:
        rtf = float(value)
    except (TypeError, ValueError):
        rtf = math.nan
    if isinstance(value, bool) or not 0 < rtf < math.inf:
        raise OptionError(f"must be 'max' or a positive number, got {value!r}")
    return rtf


@dataclass(frozen=True)
class RunOptions:
    """The runner's options, named as the command line's (``docs/running.md``); None
    leaves a choice to the scenario or the law. Each is checked as the object is made.

    :raises OptionError: naming the option as the command line spells it.
    """

    layout: str | None = None  # "single" unless rehearsing (then "per-agent"), or "groups" with groups
    groups: int | None = None  # the groups layout's processes (docs/speed.md#groups)
    expose: tuple[int, ...] | None = None  # the scenario's expose (agent ids: checked with the scenario)
    L: float | None = None
    seed: int | None = None
    tol: float | None = None
    hold: float | None = None
    duration: float | None = None
    rate: float | None = None
    mode: str | None = None
    safety: str | None = None  # "on" or "off"
    rtf: str | float | None = None  # "max", or X sim s per wall s (kept as the simulator's float: max is 0)
    startup_timeout: float = STARTUP_TIMEOUT_SEC
    external_agents: bool = False
    record: Path | None = None
    keep_going: bool = False
    rehearsal: bool = False
    gui: bool = False
    foxglove: int | None = None
    foxglove_wait: bool = False
    kill_agent: int | None = None
    stop_agent: int | None = None
    stop_for: float = 2.0  # wall s
    kill_simulator: bool = False
    at: float = 5.0
    plots: bool = True
    auth: bool = True  # the team's messages signed and checked (docs/faults.md#authenticated-team-messages)

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.default is not None and not isinstance(f.default, bool) and getattr(self, f.name) is None:
                raise OptionError(f"--{f.name.replace('_', '-')} must be given a value, got None")
        for name in ("external_agents", "keep_going", "rehearsal", "gui", "plots", "foxglove_wait", "auth",
                     "kill_simulator"):  # fmt: skip
            if not isinstance(getattr(self, name), bool):
                raise OptionError(f"{name} must be True or False, got {getattr(self, name)!r}")
        _choice("layout", self.layout, LAYOUTS)
        if self.mode is not None and not isinstance(self.mode, str):  # the model's modes: checked with the scenario
            raise OptionError(f"--mode must be the name of a simulator world, got {self.mode!r}")
        _choice("safety", self.safety, ("on", "off"))
        for name in ("tol", "hold", "duration", "rate", "startup_timeout", "stop_for"):
            value = getattr(self, name)
            if value is not None and not (_is_number(value) and value > 0):
                raise OptionError(f"--{name.replace('_', '-')} must be positive, got {value}")
        for name in ("L", "at"):
            if getattr(self, name) is not None and not _is_number(getattr(self, name)):
                raise OptionError(f"--{name} must be a number, got {getattr(self, name)!r}")
        for name in ("seed", "kill_agent", "stop_agent", "foxglove", "groups"):
            value = getattr(self, name)
            if value is not None and (isinstance(value, bool) or not isinstance(value, int)):
                raise OptionError(f"--{name.replace('_', '-')} must be a whole number, got {value!r}")
        if self.expose is not None:
            if not isinstance(self.expose, (list, tuple)):
                raise OptionError(f"--expose must be agent ids, got {self.expose!r}")
            object.__setattr__(self, "expose", tuple(self.expose))
        if self.rtf is not None:
            try:
                object.__setattr__(self, "rtf", real_time_factor(self.rtf))
            except OptionError as exc:
                raise OptionError(f"argument --rtf: {exc}") from None
        if self.gui and not os.environ.get("DISPLAY"):
            raise OptionError("--gui opens a window, but DISPLAY is not set: run it on a desktop, or under a virtual "
                              "X server (xvfb-run -a ...; docs/watching.md)")  # fmt: skip
        if self.foxglove is not None and not 0 <= self.foxglove < 65536:
            raise OptionError(f"--foxglove PORT must be a port number (0: any free one), got {self.foxglove}")
        if self.foxglove_wait and self.foxglove is None:
            raise OptionError("--foxglove-wait waits for a client of --foxglove: give --foxglove too")
        if self.rehearsal and not self.auth:
            raise OptionError("--no-auth: a rehearsal is a deployment's, and a deployment's team traffic is always "
                              "authenticated")  # fmt: skip
        faults = [f"--{n.replace('_', '-')}" for n in ("kill_agent", "stop_agent") if getattr(self, n) is not None]
        faults += ["--kill-simulator"] if self.kill_simulator else []
        if len(faults) > 1:
            raise OptionError(f"one fault a run: {' and '.join(faults)} were given")
        if faults and self.external_agents:
            raise OptionError(f"{faults[0]} needs agents this run starts, not --external-agents")
        if self.stop_for > MAX_STOP_S:
            raise OptionError(f"--stop-for must be at most {MAX_STOP_S:g} s (a run whose sim time stands still "
                              f"longer is stuck), got {self.stop_for:g}")  # fmt: skip
        if self.record is not None:
            object.__setattr__(self, "record", Path(self.record))

    @classmethod
    def of(cls, options: Mapping[str, Any]) -> RunOptions:
        """From keyword arguments, an unknown name refused by name."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(options) - known)
        if unknown:
            raise OptionError(f"unknown runner option(s) {unknown}; the options are {sorted(known)}")
        return cls(**options)


def agent_ids(text: str) -> list[int]:
    """A command line's comma-separated agent ids (``--expose 0,17,512``; "": none)."""
    try:
        return [int(i) for i in text.split(",") if i.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"agent ids separated by commas, got {text!r}") from None


def _choice(name: str, value: Any, allowed: tuple[str, ...]) -> None:
    if value is not None and value not in allowed:
        raise OptionError(f"--{name} must be one of {list(allowed)}, got {value!r}")


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)

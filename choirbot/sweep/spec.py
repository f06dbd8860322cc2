"""Sweep files: a scenario, what to vary in it, and the runs that makes, checked before any run.

A sweep file names a scenario file, the fields to vary by their dotted paths in it
(``guidance.parameters.gain``, ``initial.perturbation.seed``, ``N``; a path under
``options.`` varies a runner option, and ``options`` itself sets of them), how to combine them (every combination, or a
random sample), repeats, and the runner's options for every run. :func:`load_sweep`
reads it into an immutable :class:`Sweep`; :meth:`Sweep.runs` expands it into the
runs, each a scenario document of its own and a key that names its result. Nothing
here starts a process or imports Dask; :meth:`Sweep.check` plans every run as the
runner would, which imports their laws.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from choirbot.core.scenario import FIELDS, read_yaml, scenario_document, scenario_from_dict
from choirbot.errors import ChoirbotError, ScenarioError

SWEEP_FIELDS = {"name", "scenario", "vary", "combine", "samples", "seed", "repeats", "options", "out"}
COMBINATIONS = ("product", "random")
#: Runner options a sweep does not take: each watches or records one run, or waits for
#: agents someone starts by hand.
NOT_IN_SWEEPS = ("gui", "foxglove", "foxglove_wait", "external_agents", "record")
#: A sweep's runs draw no plots or video unless its options say so: a study wants the table.
SWEEP_DEFAULTS = MappingProxyType({"plots": False})
OPTIONS_PREFIX = "options."
#: A varied path whose values are mappings of runner options, each applied whole: options
#: that go together (a fault and its time) or exclude each other (two faults).
OPTION_SETS = "options"


class SweepError(ChoirbotError, ValueError):
    """Raised when a sweep file, or a run it makes, cannot be run."""


@dataclass(frozen=True)
class Axis:
    """One varied field: its dotted ``path`` and its ``values`` (a list), or for a random
    sample, a continuous ``uniform`` interval instead."""

    path: str
    values: tuple[Any, ...] = ()
    uniform: tuple[float, float] | None = None

    @property
    def is_option(self) -> bool:
        return self.path.startswith(OPTIONS_PREFIX) or self.path == OPTION_SETS

    def draw(self, rng: np.random.Generator) -> Any:
        if self.uniform is not None:
            return float(rng.uniform(*self.uniform))
        return self.values[int(rng.integers(len(self.values)))]


@dataclass(frozen=True)
class SweepRun:
    """One run of a sweep: its place in it, its ``values`` by path, the scenario
    document with them applied, the runner's options, and its ``key``: a digest of all
    of that and the code's version, which names its result (:mod:`choirbot.sweep.table`)."""

    index: int
    repeat: int
    values: Mapping[str, Any]
    scenario: Mapping[str, Any]
    options: Mapping[str, Any]
    key: str

    @property
    def label(self) -> str:
        """The run in words, for errors and the progress line."""
        varied = ", ".join(f"{p} = {v}" for p, v in self.values.items())
        return f"run {self.index} ({varied}{', ' if varied else ''}repeat {self.repeat})"


@dataclass(frozen=True)
class Sweep:
    """A sweep file (``file``), checked: ``scenario`` is the scenario file's parsed
    document, ``folder`` where it is (law modules are looked for there first)."""

    file: Path
    name: str
    scenario_file: Path
    scenario: Mapping[str, Any]
    folder: Path
    axes: tuple[Axis, ...]
    combine: str
    samples: int | None
    seed: int
    repeats: int
    options: Mapping[str, Any]
    out: Path | None

    def points(self) -> list[dict[str, Any]]:
        """The varied values of each run before repeats: every combination, or ``samples`` draws."""
        if self.combine == "product":
            grid = itertools.product(*(a.values for a in self.axes))
            return [dict(zip((a.path for a in self.axes), combo, strict=True)) for combo in grid]
        rng = np.random.default_rng(self.seed)
        return [{a.path: a.draw(rng) for a in self.axes} for _ in range(self.samples or 0)]

    def runs(self, code_version: str) -> list[SweepRun]:
        """Every run, in order, keyed with ``code_version`` (:func:`choirbot.sweep.version.code_version`).
        A random sample's draws are runs of their own even where two draw the same values
        (their keys hold the draw's number); a combination given twice is refused.

        :raises SweepError: for a path through something other than a mapping, or a
            combination that comes twice.
        """
        runs: list[SweepRun] = []
        keys: dict[str, SweepRun] = {}
        for draw, point in enumerate(self.points()):
            doc = copy.deepcopy(dict(self.scenario))
            options = {**SWEEP_DEFAULTS, **self.options}
            for path, value in point.items():
                if path == OPTION_SETS:
                    options.update(value)
                elif path.startswith(OPTIONS_PREFIX):
                    options[path[len(OPTIONS_PREFIX) :]] = value
                else:
                    try:
                        set_path(doc, path, value)
                    except SweepError as exc:
                        raise SweepError(f"{self.file}: {exc}") from None
            for repeat in range(self.repeats):
                key = run_key(doc, options, repeat, code_version, draw if self.combine == "random" else None)
                run = SweepRun(len(runs), repeat, MappingProxyType(dict(point)), MappingProxyType(doc),
                               MappingProxyType(options), key)  # fmt: skip
                if key in keys:
                    raise SweepError(f"{self.file}: {run.label} is {keys[key].label} again (a value listed twice?): "
                                     "repeats runs a combination more than once")  # fmt: skip
                keys[key] = run
                runs.append(run)
        return runs

    def check(self, runs: list[SweepRun]) -> None:
        """Plan every run as the runner would, so that a value that does not fit fails
        here, named, before any run starts.

        :raises SweepError: naming the run's values and what is wrong.
        """
        from choirbot.runner.options import RunOptions
        from choirbot.runner.plan import make_plan

        seen: set[str] = set()
        for r in runs:
            if r.repeat:  # a repeat plans as its first
                continue
            digest = json.dumps([r.scenario, r.options], sort_keys=True, default=str)
            if digest in seen:
                continue
            seen.add(digest)
            try:
                make_plan(build_scenario(r.scenario, self.folder), RunOptions.of(r.options))
            except ChoirbotError as exc:
                raise SweepError(f"{self.file}: {r.label}: {exc}") from None


def build_scenario(doc: Mapping[str, Any], folder: Path):
    """A run's :class:`~choirbot.core.scenario.Scenario`, from its document."""
    return scenario_from_dict(copy.deepcopy(dict(doc)), folder=folder)


def set_path(doc: dict, path: str, value: Any) -> None:
    """Put ``value`` at the dotted ``path`` of a scenario document, making the mappings
    on the way that are missing.

    :raises SweepError: if a part on the way holds something other than a mapping.
    """
    parts = path.split(".")
    node = doc
    for depth, part in enumerate(parts[:-1]):
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise SweepError(f"vary: {path}: {'.'.join(parts[: depth + 1])} is {child!r} in the scenario, "
                             "not a mapping with fields")  # fmt: skip
        node = child
    node[parts[-1]] = value


def run_key(doc: Mapping[str, Any], options: Mapping[str, Any], repeat: int, code_version: str,
            draw: int | None = None) -> str:  # fmt: skip
    """The digest that names a run's result: the same scenario, options, repeat and code
    (and for a random sample, the same draw) give the same key, so a resumed sweep
    knows what it has."""
    text = json.dumps({"scenario": doc, "options": options, "repeat": repeat, "code": code_version, "draw": draw},
                      sort_keys=True, default=str)  # fmt: skip
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def load_sweep(path: str | Path) -> Sweep:
    """Read and check a sweep file (see the module's docstring and ``docs/sweeps.md``).

    :raises SweepError: naming the file and the field.
    """
    path = Path(path)
    doc = read_yaml(path, "sweep", SweepError)
    try:
        return _sweep(doc, path)
    except SweepError as exc:
        raise SweepError(f"{path}: {exc}") from None


def _sweep(doc: Any, path: Path) -> Sweep:
    if not isinstance(doc, dict):
        raise SweepError("a sweep must be a mapping of fields")
    unknown = sorted(set(doc) - SWEEP_FIELDS)
    if unknown:
        raise SweepError(f"unknown field(s) {unknown}; expected some of {sorted(SWEEP_FIELDS)}")
    if not isinstance(doc.get("scenario"), str):
        raise SweepError("'scenario' must name the scenario file to run (relative to the sweep file)")
    scenario_file = (path.parent / doc["scenario"]).resolve()
    try:
        scenario = scenario_document(scenario_file)
    except ScenarioError as exc:
        raise SweepError(f"scenario: {exc}") from None
    if not isinstance(scenario, dict):
        raise SweepError(f"scenario {scenario_file}: a scenario must be a mapping of fields")
    vary = doc.get("vary", {})
    if not isinstance(vary, dict):
        raise SweepError(f"'vary' maps dotted paths to values, got {vary!r}")
    combine = doc.get("combine", "product")
    if combine not in COMBINATIONS:
        raise SweepError(f"combine must be one of {list(COMBINATIONS)}, got {combine!r}")
    axes = tuple(_axis(str(p), spec, combine) for p, spec in vary.items())
    samples = doc.get("samples")
    if combine == "random":
        samples = _whole("samples", samples, low=1)
    elif samples is not None:
        raise SweepError("'samples' is the size of a random sample: give it with combine: random")
    options = doc.get("options", {})
    if not isinstance(options, dict):
        raise SweepError(f"'options' maps the runner's options to values, got {options!r}")
    _check_options(options)
    out = doc.get("out")
    if out is not None and not isinstance(out, str):
        raise SweepError(f"'out' is a folder, got {out!r}")
    name = doc.get("name", re.sub(r"[^\w.-]", "_", path.stem))
    return Sweep(
        file=path,
        name=str(name),
        scenario_file=scenario_file,
        scenario=MappingProxyType(scenario),
        folder=scenario_file.parent,
        axes=axes,
        combine=combine,
        samples=samples,
        seed=_whole("seed", doc.get("seed", 0), low=0),
        repeats=_whole("repeats", doc.get("repeats", 1), low=1),
        options=MappingProxyType(dict(options)),
        out=None if out is None else (path.parent / out),
    )


def _axis(path: str, spec: Any, combine: str) -> Axis:
    where = f"vary: {path}"
    if path == OPTION_SETS:
        if not (isinstance(spec, list) and spec and all(isinstance(v, dict) for v in spec)):
            raise SweepError(f"{where}: give a list of mappings of runner options, each applied whole, got {spec!r}")
        for value in spec:
            _check_options(value, where)
        return Axis(path, tuple(spec))
    if path.startswith(OPTIONS_PREFIX):
        _check_options({path[len(OPTIONS_PREFIX) :]: None}, where)
    elif path.split(".")[0] not in FIELDS:
        raise SweepError(f"{where}: '{path.split('.')[0]}' is not a scenario field (fields: {sorted(FIELDS)}; "
                         "a runner option is options.NAME)")  # fmt: skip
    if isinstance(spec, list):
        if not spec:
            raise SweepError(f"{where}: an empty list of values")
        return Axis(path, tuple(spec))
    if isinstance(spec, dict) and len(spec) == 1:
        ((kind, args),) = spec.items()
        if kind == "range":
            return Axis(path, tuple(_range(where, args)))
        if kind == "linspace":
            if not (isinstance(args, list) and len(args) == 3):
                raise SweepError(f"{where}: linspace is [start, stop, count], got {args!r}")
            start, stop = (_finite(where, v) for v in args[:2])
            count = _whole(f"{where}: linspace's count", args[2], low=1)
            return Axis(path, tuple(float(v) for v in np.linspace(start, stop, count)))
        if kind == "uniform":
            if combine != "random":
                raise SweepError(f"{where}: uniform draws values at random: it needs combine: random")
            if not (isinstance(args, list) and len(args) == 2):
                raise SweepError(f"{where}: uniform is [low, high], got {args!r}")
            low, high = (_finite(where, v) for v in args)
            if not low < high:
                raise SweepError(f"{where}: uniform needs low < high, got {args!r}")
            return Axis(path, uniform=(low, high))
    raise SweepError(f"{where}: give a list of values, or one of {{range: [start, stop, step]}}, "
                     f"{{linspace: [start, stop, count]}}, {{uniform: [low, high]}}; got {spec!r}")  # fmt: skip


def _range(where: str, args: Any) -> range:
    """Python's ``range``: whole numbers from start up to, not including, stop."""
    if not (isinstance(args, list) and 1 <= len(args) <= 3 and all(_is_whole(v) for v in args)):
        raise SweepError(f"{where}: range is [stop], [start, stop] or [start, stop, step] of whole numbers "
                         f"(floats: linspace), got {args!r}")  # fmt: skip
    if len(args) == 3 and args[2] == 0:
        raise SweepError(f"{where}: range's step must not be 0")
    values = range(*args)
    if not values:
        raise SweepError(f"{where}: range {args} holds no value")
    return values


def _check_options(options: Mapping[str, Any], where: str = "options") -> None:
    from choirbot.runner.options import OptionError, RunOptions

    known = {f.name for f in fields(RunOptions)}
    for name in options:
        if name in NOT_IN_SWEEPS:
            raise SweepError(f"{where}: {name} is not for a sweep (it watches or records one run, or waits for "
                             "agents started by hand): run that one with choirbot run")  # fmt: skip
        if name not in known:
            allowed = sorted(known - set(NOT_IN_SWEEPS))
            raise SweepError(f"{where}: unknown runner option {name!r}; the options are {allowed}")
    if where == "options":
        try:
            RunOptions.of({**SWEEP_DEFAULTS, **options})
        except OptionError as exc:
            raise SweepError(f"options: {exc}") from None


def _is_whole(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _whole(name: str, value: Any, *, low: int) -> int:
    if not _is_whole(value) or value < low:
        raise SweepError(f"{name} must be a whole number of at least {low}, got {value!r}")
    return value


def _finite(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SweepError(f"{where}: {value!r} is not a number")
    return float(value)

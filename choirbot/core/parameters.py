"""Parameters a scenario gives to a law: declared once on the class, checked before a run.

A guidance or controller class lists its parameters as class attributes::

    class DisplacementFormation(DistributedControlGuidance):
        gain = LawParameter(1.0, "k (1/s)", positive=True)
        offsets = LawParameter(kind="matrix", columns=2, description="every agent's offset c_i (m)")

A scenario sets them under ``guidance: {parameters: {...}}``; the runner checks them
against these declarations before anything starts (errors name the field), turns them
into ROS parameters (``params.yaml``), and the node declares and reads them, so that
``self.gain`` and ``self.offsets`` hold the values. No rclpy here: the node side is
:func:`choirbot.ros.params.declare_law_parameters`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from choirbot.errors import ScenarioError

#: Kinds of values: scalars, a list of floats, and a matrix of floats (a list of rows,
#: sent to the node flattened row by row).
KINDS = ("float", "int", "bool", "str", "floats", "matrix")
_SCALARS = {float: "float", int: "int", bool: "bool", str: "str"}


@dataclass(frozen=True)
class LawParameter:
    """One parameter of a law (see the module docstring).

    :param default: its value when the scenario gives none; None: the scenario must
        give it (or ``derive`` computes it).
    :param description: what it is, with its unit: error messages and ``params.yaml``.
    :param kind: one of :data:`KINDS`; by default the kind of ``default``.
    :param columns: for a matrix, the length of every row, or ``"square"``: as many as
        it has rows (a weight matrix's).
    :param length: for ``floats``, how many numbers (for a matrix, how many rows) each
        value holds: a number, or ``"N"``, the team's size; None: any.
    :param per_agent: the scenario gives one value per agent (a list of N), and each
        agent's node gets its own (a row of a matrix, for ``floats``).
    :param positive: numbers must be positive (and finite).
    :param derive: computes the value from the scenario when the scenario gives none.
    :param check: checks the whole value against the scenario; raises ScenarioError.
    """

    default: Any = None
    description: str = ""
    kind: str = ""
    columns: int | str | None = None
    length: int | str | None = None
    per_agent: bool = False
    positive: bool = False
    derive: Callable[[Any], Any] | None = None
    check: Callable[[Any, Any], None] | None = None

    def __post_init__(self) -> None:
        if not self.kind:
            if self.default is None:
                raise TypeError("LawParameter needs a default or a kind")
            nested = isinstance(self.default, (list, tuple)) and any(isinstance(v, (list, tuple)) for v in self.default)
            if nested:
                raise TypeError("a LawParameter whose default is a list of rows needs kind='matrix' and columns")
            kind = "floats" if isinstance(self.default, (list, tuple)) else _SCALARS.get(type(self.default))
            object.__setattr__(self, "kind", kind)
        if self.kind not in KINDS:
            raise TypeError(f"LawParameter kind must be one of {KINDS}, got {self.kind!r}")
        square = self.columns == "square"
        if self.kind == "matrix" and not (square or (isinstance(self.columns, int) and self.columns > 0)):
            raise TypeError("a matrix LawParameter needs columns: a positive number or 'square'")
        counted = isinstance(self.length, int) and not isinstance(self.length, bool) and self.length > 0
        if self.length is not None and (self.kind not in ("floats", "matrix") or not (self.length == "N" or counted)):
            raise TypeError("a LawParameter's length is for floats or a matrix: a positive number or 'N'")
        if self.default is not None and (self.per_agent or self.derive is not None):
            raise TypeError("a LawParameter with per_agent or derive takes no default (the scenario gives it)")

    def ros_value(self, value: Any, where: str, n: int | None = None) -> Any:
        """One agent's value as a ROS parameter value (float, int, bool, str, or a
        list of floats), in a team of ``n``; :raises ScenarioError: naming ``where``."""
        if self.kind in ("floats", "matrix"):
            array = _floats(value, where, self)
            length = n if self.length == "N" else self.length
            if length is not None and len(array) != length:
                what = "numbers" if self.kind == "floats" else "rows"
                team = f" (N = {n}, one per agent)" if self.length == "N" else ""
                raise ScenarioError(f"{where} must hold {length} {what}{team}, got {len(array)}: {value!r}")
            if self.positive and not np.all(array > 0):
                raise ScenarioError(f"{where} must hold positive numbers, got {value!r}")
            return [float(v) for v in array.ravel()]
        if self.kind == "bool":
            if not isinstance(value, bool):
                raise ScenarioError(f"{where} must be true or false, got {value!r}")
            return value
        if self.kind == "str":
            if not isinstance(value, str):
                raise ScenarioError(f"{where} must be a string, got {value!r}")
            return value
        checked = number(value, where, integer=self.kind == "int")
        if self.positive and not checked > 0:
            raise ScenarioError(f"{where} must be positive, got {value!r}")
        return checked

    def agent_values(self, value: Any, n: int, where: str) -> list[Any]:
        """Every agent's ROS value, from the scenario's ``value``."""
        if not self.per_agent:
            return [self.ros_value(value, where, n)] * n
        if not isinstance(value, (list, tuple)) or len(value) != n:
            raise ScenarioError(f"{where} must hold one value per agent (N = {n}), got {value!r}")
        return [self.ros_value(v, f"{where}[{i}]", n) for i, v in enumerate(value)]

    def from_ros(self, value: Any) -> Any:
        """What the node's attribute holds: arrays for ``floats`` and ``matrix``."""
        if self.kind == "floats":
            return np.array(value, dtype=float)
        if self.kind == "matrix":
            return np.array(value, dtype=float).reshape(-1, self.matrix_columns(len(value)))
        return value

    def matrix_columns(self, size: int) -> int | None:
        """The columns of this matrix parameter sent flattened as ``size`` numbers (None:
        no matrix of its shape has that many)."""
        if self.columns == "square":
            side = round(size**0.5)
            return side if side * side == size and size else None
        return self.columns if size % self.columns == 0 else None

    @property
    def shape_words(self) -> str:
        """What shape its values have, in words."""
        if self.kind == "floats":
            return "a list of numbers"
        return (
            "a square matrix (a list of rows)"
            if self.columns == "square"
            else f"a list of rows of {self.columns} numbers"
        )


def number(value: Any, where: str, *, integer: bool = False) -> float | int:
    """:raises ScenarioError: unless a finite number (an integer, with ``integer``)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or (integer and not isinstance(value, int)):
        raise ScenarioError(f"{where} must be {'an integer' if integer else 'a number'}, got {value!r}")
    if not np.isfinite(value):
        raise ScenarioError(f"{where} must be finite, got {value!r}")
    return int(value) if integer else float(value)


def _floats(value: Any, where: str, spec: LawParameter) -> np.ndarray:
    kind, columns, shape = spec.kind, spec.columns, spec.shape_words
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ScenarioError(f"{where} must be {shape}, got {value!r}") from None
    if isinstance(value, (str, bool)) or array.ndim != (1 if kind == "floats" else 2) or array.size == 0:
        raise ScenarioError(f"{where} must be {shape}, got {value!r}")
    if kind == "matrix" and array.shape[1] != (array.shape[0] if columns == "square" else columns):
        raise ScenarioError(f"{where} must be {shape}, got {array.shape[0]} row(s) of {array.shape[1]}")
    if not np.all(np.isfinite(array)):
        raise ScenarioError(f"{where} must hold finite numbers, got {value!r}")
    return array


def _plain(value: Any) -> Any:
    """Numpy arrays and numbers as Python lists and numbers, as files hold them."""
    if isinstance(value, (np.ndarray, np.generic)):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _law_code(function: Callable, where: str, *args: Any) -> Any:
    """Call a law's own ``derive`` or ``check``: what it raises names the field."""
    try:
        return function(*args)
    except ScenarioError:
        raise
    except Exception as exc:  # noqa: BLE001 - the law's code may raise anything: name the field
        raise ScenarioError(f"{where}: {type(exc).__name__}: {exc}") from None


def law_parameters(cls: type) -> dict[str, LawParameter]:
    """The parameters a class declares, its bases' included (by name, bases first); a
    class that sets a base's parameter to None takes it away (a law without the base's
    planner has no use for its gains)."""
    found: dict[str, LawParameter] = {}
    for klass in reversed(cls.__mro__):
        for name, value in vars(klass).items():
            if isinstance(value, LawParameter):
                found[name] = value
            elif value is None:
                found.pop(name, None)
    return found


def resolve_parameters(
    specs: Mapping[str, LawParameter], given: Mapping[str, Any], scenario: Any, section: str
) -> dict[str, Any]:
    """The complete parameters of one node class: ``given`` (from the scenario file),
    defaults and derived values filled in, every value checked (each agent's, as its
    node will get it).

    :param section: where they are in the scenario (``guidance.parameters``), for errors.
    :raises ScenarioError: for an unknown, missing or ill-typed parameter.
    """
    unknown = sorted(set(given) - set(specs))
    if unknown:
        takes = ", ".join(sorted(specs)) or "none"
        raise ScenarioError(f"{section}: unknown parameter(s) {unknown}; this class takes: {takes}")
    values: dict[str, Any] = {}
    for name, spec in specs.items():
        where = f"{section}.{name}"
        if name in given:
            value = given[name]
        elif spec.default is not None:
            value = spec.default
        elif spec.derive is None:
            raise ScenarioError(f"{where} is missing ({spec.description})")
        else:
            value = _law_code(spec.derive, where, scenario)
        value = _plain(value)
        spec.agent_values(value, scenario.n, where)  # every agent's value is checked
        if spec.check is not None:
            _law_code(spec.check, where, value, scenario)
        values[name] = value
    return values

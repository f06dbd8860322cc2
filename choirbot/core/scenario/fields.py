"""The top-level fields of a scenario file, listed once.

Everything that needs to know them derives from :data:`FILE_FIELDS`: the parser's
check for unknown fields (:data:`FIELDS`, which a sweep's ``vary`` paths are checked
against too), the fields it copies onto the :class:`~choirbot.core.scenario.spec.Scenario`
as they are (:data:`COPIED`) or reads as numbers (:data:`TIMES`, which the scenario
also validates), and the saver, which writes them in this order. A new field goes
here, and, if it is a section, into the parser and the saver as well.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum


class Kind(Enum):
    """How a top-level field is read from a scenario file and written back to one."""

    #: Copied as is onto the scenario's attribute of the same name, and saved from it.
    COPIED = "copied"
    #: The same, read as a number: the run's tolerance and times.
    NUMBER = "number"
    #: Read by a parser of its own (:mod:`choirbot.core.scenario.parse`) and written by
    #: a writer of its own (:mod:`choirbot.core.scenario.save`).
    SECTION = "section"
    #: Read, never saved: the rows a saved file holds imply it (``N``).
    IMPLIED = "implied"


@dataclass(frozen=True)
class FileField:
    """A top-level field of a scenario file. A saved file leaves out the fields that are
    None and, for a ``sparse`` one, those that hold the scenario's default, which is what
    a file that leaves it out reads back as."""

    name: str
    kind: Kind
    sparse: bool = False


#: Every top-level field, in the order a saved scenario file holds them.
FILE_FIELDS: tuple[FileField, ...] = (
    FileField("name", Kind.COPIED),
    FileField("robot", Kind.SECTION),
    FileField("simulator_mode", Kind.COPIED),
    FileField("N", Kind.IMPLIED),
    FileField("target", Kind.SECTION),
    FileField("graph", Kind.SECTION),
    FileField("leaders", Kind.COPIED, sparse=True),
    FileField("safety", Kind.SECTION),
    FileField("enable_stamped_cmd_vel", Kind.COPIED, sparse=True),
    FileField("pose_source", Kind.COPIED, sparse=True),
    FileField("watchdog", Kind.SECTION),
    FileField("tasks", Kind.SECTION),
    FileField("initial", Kind.SECTION),
    FileField("guidance", Kind.SECTION),
    FileField("controller", Kind.SECTION),
    FileField("tolerance_m", Kind.NUMBER),
    FileField("hold_s", Kind.NUMBER),
    FileField("duration_s", Kind.NUMBER),
    FileField("takeoff_height_m", Kind.SECTION),
    FileField("robot_names", Kind.COPIED),
    FileField("groups", Kind.COPIED),
    FileField("expose", Kind.COPIED),
)

#: The names of the top-level fields: a scenario file holds no others.
FIELDS = frozenset(f.name for f in FILE_FIELDS)

#: The fields read and saved as they are, by their names in a file and in the scenario.
COPIED = tuple(f.name for f in FILE_FIELDS if f.kind is Kind.COPIED)

#: The run's tolerance and times, by their names in a scenario file and in the scenario.
TIMES = tuple(f.name for f in FILE_FIELDS if f.kind is Kind.NUMBER)

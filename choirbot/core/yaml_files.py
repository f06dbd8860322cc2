"""The toolbox's YAML, read and written one way: the files a person writes (a scenario,
a sweep) read fast, with errors that name the file; the files a person or ROS 2 reads
(a scenario as run, a parameter file) written plainly.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from choirbot.errors import ChoirbotError, ScenarioError


class _PlainDumper(yaml.SafeDumper):
    """No anchors and aliases: rcl's parameter-file parser refuses them."""

    def ignore_aliases(self, data: Any) -> bool:
        return True


def plain_yaml(doc: Any) -> str:
    """YAML for a file ROS 2 or a person reads: key order kept, short lists inline, no aliases."""
    return yaml.dump(doc, Dumper=_PlainDumper, sort_keys=False, default_flow_style=None)


#: libyaml's loader where PyYAML has it: a scenario of 1,000 robots takes seconds in pure Python.
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def read_yaml(path: Path, what: str, error: type[ChoirbotError] = ScenarioError) -> Any:
    """A YAML file's document; a file that cannot be read or parsed raises ``error``,
    naming it as a ``what`` (a scenario, a sweep)."""
    try:
        with open(path) as stream:  # YAML's errors name the file
            return yaml.load(stream, Loader=_LOADER)
    except OSError as exc:
        raise error(f"cannot read {what} {path}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise error(f"{path}: not valid YAML: {exc}") from None

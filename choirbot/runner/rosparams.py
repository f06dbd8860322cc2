"""Write node parameters as a standard ROS 2 parameter file (``--params-file``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from choirbot.core.scenario import plain_yaml


def write_params_file(path: Path, nodes: dict[str, dict[str, Any]]) -> Path:
    """Write ``{"/ns/node": {name: value}}`` in the ``ros__parameters`` layout.

    Floats stay floats (``3.0``), so a full ROS 2 install reads the same types.
    """
    doc = {node: {"ros__parameters": params} for node, params in nodes.items()}
    path.write_text(plain_yaml(doc))
    return path

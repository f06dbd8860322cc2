"""The code's version, as a sweep keys its results: a digest of the sources that decide a run."""

from __future__ import annotations

import hashlib
from importlib import import_module
from pathlib import Path

#: The packages whose files decide what a run does (the robots' URDF and the DDS profile included).
PACKAGES = ("choirbot", "sim_bridge", "choirbot_examples")
SUFFIXES = (".py", ".yaml", ".urdf", ".xml")
#: What has no say in a run's result: the sweep's own machinery, the command line, and
#: the bundled sweep and scenario files (a run's scenario is in its key already).
LEFT_OUT = ("choirbot/sweep", "choirbot/cli", "choirbot_examples/sweeps", "choirbot_examples/scenarios")


def code_version(law_folder: Path | None = None) -> str:
    """A digest of this installation's sources (but :data:`LEFT_OUT`) and of the law
    modules beside a scenario (``law_folder``): the same on every machine that has the
    same code, and different after any change to what decides a run, committed or not,
    so a resumed sweep never mixes results of two versions."""
    digest = hashlib.sha256()
    roots = [Path(import_module(p).__file__).parent for p in PACKAGES]
    for root in roots:
        for path in sorted(root.rglob("*")):
            name = path.relative_to(root.parent).as_posix()
            if path.suffix in SUFFIXES and "__pycache__" not in path.parts and not name.startswith(LEFT_OUT):
                digest.update(f"{name}\0".encode())
                digest.update(path.read_bytes())
    if law_folder is not None and not any(law_folder.is_relative_to(r) for r in roots):
        for path in sorted(law_folder.glob("*.py")):
            digest.update(f"{path.name}\0".encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:12]

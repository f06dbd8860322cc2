"""``module:Name`` references, as a scenario names its law's classes and its robot.

The module is looked for next to the scenario file first (``module.py`` there), then
among installed packages; ``file.py:Name`` names a file relative to the scenario file.
What a reference names is saved back absolute (a file's absolute path), so that every
process of a run, started anywhere, finds the same thing.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
import zlib
from pathlib import Path
from types import ModuleType
from typing import Any

from choirbot.errors import ScenarioError, where_it_failed


def load_reference(reference: str, folder: Path | None, where: str) -> tuple[Any, str]:
    """What a ``module:Name`` or ``file.py:Name`` reference names, and the reference to
    save for it (absolute, for a file). ``where`` names the field in errors.

    :raises ScenarioError: when the module or the name cannot be found or imported.
    """
    module_name, _, name = reference.partition(":")
    where = f"{where} {reference!r}"
    path = None
    if module_name.endswith(".py"):
        path = Path(module_name) if folder is None else folder / module_name
        if not path.is_file():
            raise ScenarioError(f"{where}: no file {path}")
    elif folder is not None and (folder / f"{module_name.replace('.', '/')}.py").is_file():
        path = folder / f"{module_name.replace('.', '/')}.py"
    try:
        module = module_from_file(path.resolve()) if path is not None else importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if path is None and exc.name is not None and module_name.startswith(exc.name):
            next_to = f"no {module_name}.py next to the scenario ({folder}), and " if folder is not None else ""
            raise ScenarioError(f"{where}: {next_to}no installed module {module_name}") from None
        raise ScenarioError(f"{where}: importing {module_name} failed: {where_it_failed(exc, __file__)}") from None
    except Exception as exc:  # noqa: BLE001 - the user's module may raise anything: name it
        raise ScenarioError(f"{where}: importing {module_name} failed: {where_it_failed(exc, __file__)}") from None
    found = getattr(module, name, None)
    if found is None:
        raise ScenarioError(f"{where}: module {module_name} ({module.__file__ or 'a folder'}) has no {name}")
    return found, reference if path is None else f"{path.resolve()}:{name}"


def resolved(reference: Any) -> Any:
    """A part a plugin names: the object itself, or what its absolute ``module:Name``
    reference names (the toolbox's own parts are named so that the layer that holds
    the plugin does not import the layers that use each part)."""
    return load_reference(reference, None, "reference")[0] if isinstance(reference, str) else reference


def module_from_file(path: Path) -> ModuleType:
    """Import a user's file (once), with its folder on the path so that it imports its
    neighbours as it would when run from there."""
    name = f"choirbot_user_{path.stem}_{zlib.crc32(str(path).encode()):08x}"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    if str(path.parent) not in sys.path:
        sys.path.append(str(path.parent))  # after everything else: it shadows nothing
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module

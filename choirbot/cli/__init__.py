"""The ``choirbot`` command (its verbs: :mod:`choirbot.cli.command`). ``main`` is its entry
point: setup.py's console script, ``python -m choirbot.cli`` and run.py call it."""

from choirbot.cli.command import main

__all__ = ["main"]

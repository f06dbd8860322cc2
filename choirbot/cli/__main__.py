"""``python -m choirbot.cli``: the ``choirbot`` command."""

import sys

from choirbot.cli import main

if __name__ == "__main__":  # a spawned child (the runner's video, choirbot.runner.report) imports this again
    sys.exit(main())

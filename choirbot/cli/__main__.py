"""``python -m choirbot.cli``: the ``choirbot`` command."""

import sys

from choirbot.cli import main

if __name__ == "__main__":
    sys.exit(main())

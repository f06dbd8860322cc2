"""``python -m choirbot.cli``: the ``choirbot`` command."""

import sys

from choirbot.cli import main

sys.exit(main())

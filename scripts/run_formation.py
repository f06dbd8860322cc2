#!/usr/bin/env python3
"""The seed's command: run the formation-control flagship end to end, in place of ``ros2 launch``.

The same runner as ``choirbot run SCENARIO`` (:mod:`choirbot.cli.run`, on
:func:`choirbot.runner.run`), with the scenario an option: the seed's hexagon
(``choirbot_examples/scenarios/hexagon.yaml``) unless ``--scenario`` names another, or
``--robots N`` for a generated N-robot formation. ``--help`` lists every option.
"""

import sys

from choirbot.cli.run import main

if __name__ == "__main__":
    sys.exit(main(flagship=True))

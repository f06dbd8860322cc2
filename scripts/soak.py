#!/usr/bin/env python3
"""The soak: hundreds of runs under faults and load, each judged (choirbot.soak; docs/faults.md#the-soak).

python3 run.py python scripts/soak.py --runs 500 --seed 1 --busy 2
"""

import sys

from choirbot.soak.cli import main

if __name__ == "__main__":
    sys.exit(main())

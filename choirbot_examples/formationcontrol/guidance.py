"""``choirbot_formationcontrol_guidance``: one agent's formation guidance node."""

import sys

from choirbot.ros.spin import run_nodes

from . import make_guidance


def main(args: list[str] | None = None) -> int:
    return run_nodes([make_guidance], args)


if __name__ == "__main__":
    sys.exit(main())

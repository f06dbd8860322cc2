"""``choirbot_formationcontrol_controller``: one agent's unicycle velocity controller."""

import sys

from choirbot.ros.spin import run_nodes

from . import make_controller


def main(args: list[str] | None = None) -> int:
    return run_nodes([make_controller], args)


if __name__ == "__main__":
    sys.exit(main())

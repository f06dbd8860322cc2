"""``choirbot_formationcontrol_agent``: one agent's guidance and controller in one process.

Both nodes live in the namespace given by ``--ros-args -r __ns:=/agent_i`` and read
their sections (``/agent_i/guidance``, ``/agent_i/controller``) of ``--params-file``.
"""

import sys

from choirbot.spin import run_nodes

from . import make_controller, make_guidance


def main(args: list[str] | None = None) -> int:
    return run_nodes([make_guidance, make_controller], args)


if __name__ == "__main__":
    sys.exit(main())

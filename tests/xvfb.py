"""A virtual X server of a test's (or a benchmark's) own: Xvfb picks a free display
number and says which (``-displayfd``)."""

from __future__ import annotations

import os
import select
import subprocess
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def virtual_display(xvfb: str = "Xvfb", timeout: float = 60.0) -> Iterator[str]:
    """Run Xvfb until the block ends; yields its ``DISPLAY`` (":N")."""
    read, write = os.pipe()
    proc = subprocess.Popen(
        [xvfb, "-displayfd", str(write), "-screen", "0", "1024x768x24", "-nolisten", "tcp"],
        pass_fds=(write,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    os.close(write)
    try:
        ready, _, _ = select.select([read], [], [], timeout)
        number = os.read(read, 32).decode().strip() if ready else ""
        if not number:
            raise RuntimeError(f"Xvfb did not start within {timeout:g} s")
        yield f":{number}"
    finally:
        os.close(read)
        proc.terminate()
        proc.wait(timeout=10)

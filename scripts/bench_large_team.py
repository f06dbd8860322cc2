#!/usr/bin/env python3
"""Start-up and real-time factor of large teams: ``large_team.yaml`` at N robots.

    python3 run.py python scripts/bench_large_team.py --robots 100 300 1000 [--layouts default single]
    python3 run.py python scripts/bench_large_team.py --robots 6 24 100 300 1000 3000 10000 \\
        --layouts default single --single-up-to 300 --duration 2 --plot docs/startup.png

For each N it runs ``choirbot_examples/scenarios/large_team.yaml`` with its grid resized
to N robots (as square as N allows), as a user does (``python3 run.py run FILE
--no-plots``), held past convergence (``--tol 1e-9``) for ``--duration`` sim seconds,
in each layout asked (``default``: the runner's choice, ``groups`` for more than 24
robots; ``single``, ``per-agent``: forced, unless the runner chose it; ``--single-up-to``
leaves the forced ones out above that size, where they take minutes), and prints from its ``metrics.json`` the
start-up (processes started, nodes made, discovery) and the stepping's real-time
factor, with the 10-million-loop time of the machine before and after (machines here
differ several times over in speed from hour to hour). ``--plot`` draws start-up
against N, log-log, with lines of slope 1 and 2 beside it.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

from bench_formation import machine_speed  # noqa: E402  (the benchmarks' one loop)

#: What each ``--layouts`` name adds to the run's command line.
LAYOUT_ARGS = {"default": [], "single": ["--layout", "single"], "per-agent": ["--layout", "per-agent"]}


def grid(n: int) -> tuple[int, int]:
    """Rows and columns of N robots, as square as N allows."""
    rows = max(r for r in range(1, int(n**0.5) + 1) if n % r == 0)
    return rows, n // rows


def run_team(n: int, layout: str, duration: float, folder: Path) -> dict:
    doc = yaml.safe_load((ROOT / "choirbot_examples" / "scenarios" / "large_team.yaml").read_text())
    rows, cols = grid(n)
    doc["target"]["grid"].update(rows=rows, cols=cols)
    scenario = folder / f"team{n}.yaml"
    scenario.write_text(yaml.safe_dump(doc))
    out = folder / f"run{n}-{layout}"
    argv = [sys.executable, str(ROOT / "run.py"), "run", str(scenario), "--no-plots", "--tol", "1e-9",
            "--duration", str(duration), "--out", str(out), "--startup-timeout", "900"]  # fmt: skip
    argv += LAYOUT_ARGS[layout]
    subprocess.run(argv, capture_output=True, timeout=3600)
    return json.loads((out / "metrics.json").read_text())


def plot(rows: list[dict], path: Path, speed: str) -> None:
    """Start-up against N per layout, log-log, with slopes 1 and 2 through the
    largest team's point of a tenth of its size, for the eye."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for layout in sorted({r["layout"] for r in rows}):
        mine = sorted((r["N"], r["startup_s"]) for r in rows if r["layout"] == layout and r["startup_s"])
        ax.loglog(*zip(*mine, strict=True), "o-", label=layout)
    timed = sorted((r["N"], r["startup_s"]) for r in rows if r["startup_s"])
    top = timed[-1][0]
    n0, s0 = min(timed, key=lambda p: abs(p[0] - top / 10))
    for slope, style in ((1, ":"), (2, "--")):
        ax.loglog([n0, top], [s0, s0 * (top / n0) ** slope], "k" + style, lw=0.8, label=f"grows as N^{slope}")
    ax.set(
        xlabel="robots N",
        ylabel="start-up, wall s",
        title=f"start-up of large_team.yaml at N robots (10M-loop {speed})",
    )
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robots", type=int, nargs="+", default=[100, 300, 1000])
    parser.add_argument("--layouts", nargs="+", default=["default"], choices=list(LAYOUT_ARGS))
    parser.add_argument("--single-up-to", type=int, metavar="N",
                        help="run the forced layouts (single, per-agent) only up to N robots")  # fmt: skip
    parser.add_argument("--duration", type=float, default=5.0, help="sim seconds of each run")
    parser.add_argument("--plot", type=Path, metavar="PNG", help="draw start-up against N here (and its .json)")
    args = parser.parse_args()
    before = machine_speed()
    print(f"10M-loop before: {before:.2f} s", flush=True)
    print("| N | layout | processes | start-up s | real-time factor | stepping wall s |")
    print("|---|---|---|---|---|---|")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.robots:
            for layout in args.layouts:
                too_big = args.single_up_to is not None and n > args.single_up_to
                chosen = any(r["N"] == n and r["layout"] == layout for r in rows)  # by default
                if layout != "default" and (too_big or chosen):
                    continue
                m = run_team(n, layout, args.duration, Path(tmp))
                perf = m.get("performance", {})
                rows.append({"N": n, "layout": m.get("layout"), "processes": m.get("processes"),
                             "startup_s": m.get("startup_wall_time_s"), "rtf": perf.get("real_time_factor"),
                             "stepping_s": perf.get("stepping_wall_time_s")})  # fmt: skip
                print("| " + " | ".join(str(v) for v in rows[-1].values()) + " |", flush=True)
    after = machine_speed()
    print(f"10M-loop after: {after:.2f} s")
    if args.plot:
        speed = f"{before:.2f}-{after:.2f} s"
        plot(rows, args.plot, speed)
        args.plot.with_suffix(".json").write_text(json.dumps({"10M_loop_s": speed, "runs": rows}, indent=1) + "\n")
        print(f"plot: {args.plot}")


if __name__ == "__main__":
    main()

"""A soak run on Dask, as a sweep (``choirbot_examples/sweeps/soak.yaml``), judged from
its folder: every run without a fault ends where the sweep's ``single`` runs without one
end, to the last bit (they all run one scenario from one start); a faulted run names
its fault, and the robot of a killed agent is stopped."""

from __future__ import annotations

import json
from pathlib import Path

from choirbot.core.naming import agent_namespace
from choirbot.soak.judge import STOPPED_MPS
from choirbot.sweep.table import read_rows

FAULT_OPTIONS = ("kill_agent", "stop_agent", "kill_simulator")


def judge_sweep(folder: Path) -> list[tuple[str, list[str]]]:
    """Each run of the sweep in ``folder``: its name (index, layout, fault) and its problems."""
    rows = sorted(read_rows(folder).values(), key=lambda r: (r["run"], r["repeat"]))
    if not rows:
        raise FileNotFoundError(f"{folder}: no sweep's rows here (rows.jsonl)")
    runs = [(row, *_results(Path(row["folder"]))) for row in rows]
    plain = [(row, traj) for row, metrics, traj in runs if _fault(row) is None and not _options(row).get("rehearsal")]
    reference = next((traj for row, traj in plain if _options(row).get("layout", "single") == "single"), None)
    if reference is None and plain:
        reference = plain[0][1]
    verdicts = []
    for row, metrics, trajectories in runs:
        options, fault = _options(row), _fault(row)
        name = f"run {row['run']} ({options.get('layout', 'single')}{', rehearsal' if options.get('rehearsal') else ''}"
        name += f", {fault}: {options[fault]})" if fault else ", no fault)"
        verdicts.append((name, _problems(row, options, fault, metrics, trajectories, reference)))
    return verdicts


def _options(row: dict) -> dict:
    """The runner options a row's values set (a set of them under ``options``, or one by one)."""
    values = row["values"]
    options = dict(values.get("options") or {})
    options.update({k.removeprefix("options."): v for k, v in values.items() if k.startswith("options.")})
    return options


def _fault(row: dict) -> str | None:
    return next((f for f in FAULT_OPTIONS if _options(row).get(f) not in (None, False)), None)


def _results(folder: Path) -> tuple[dict | None, bytes | None]:
    try:
        metrics = json.loads((folder / "metrics.json").read_text())
    except (OSError, ValueError):
        metrics = None
    trajectories = folder / "trajectories.csv"
    return metrics, trajectories.read_bytes() if trajectories.exists() else None


def _problems(row: dict, options: dict, fault: str | None, metrics: dict | None, trajectories: bytes | None,
              reference: bytes | None) -> list[str]:  # fmt: skip
    if metrics is None:
        return [f"no metrics.json: {row.get('failure_reason')}"]
    if fault == "kill_simulator":
        named = (metrics.get("fault") or {}).get("killed") == "simulator"
        return (
            []
            if named and "killed the simulator" in metrics.get("end_reason", "")
            else ["the simulator's death not named"]
        )
    if not metrics.get("complete"):
        return [f"did not run to its end: {metrics.get('end_reason')}"]
    if fault == "kill_agent":
        report = metrics.get("fault") or {}
        killed = agent_namespace(options["kill_agent"])
        if report.get("killed") != killed:
            return [f"its fault report does not name {killed} killed"]
        speed = report.get("killed_robot_final_speed_mps") or 0.0
        return [] if speed <= STOPPED_MPS else [f"the killed agent's robot not stopped: {speed} m/s"]
    if fault == "stop_agent":
        stopped = agent_namespace(options["stop_agent"])
        named = (metrics.get("fault") or {}).get("stopped") == stopped
        return [] if named else [f"its fault report does not name {stopped} stopped"]
    if options.get("rehearsal"):
        return [] if "real_time" in metrics else ["a rehearsal without its real-time report"]
    if trajectories != reference:
        return [f"ended elsewhere than the sweep's single runs (t = {metrics.get('sim_time_s')} s)"]
    return []

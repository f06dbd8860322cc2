"""Whether a paced run kept its pace (choirbot.core.pace), from its simulator's log,
judged against the closed form of the wall times it is given."""

from __future__ import annotations

import pytest

from choirbot.core.pace import PaceLog, pace_line, pace_report, wall_at

TICK_NS = 10_000_000  # a 100 Hz clock


def log_of(wall_per_tick: list[tuple[int, float]], pause_at: int | None = None) -> PaceLog:
    """A log of ticks, each ``(ticks, wall s each)`` in turn; paused (and an idle second
    passed) after tick ``pause_at``."""
    log, sim_ns, wall = PaceLog(), 0, 100.0
    for ticks, each in wall_per_tick:
        for _ in range(ticks):
            sim_ns, wall = sim_ns + TICK_NS, wall + each
            log.tick(sim_ns, wall)
            if sim_ns == pause_at:
                log.pause()
                wall += 1.0
    return log


def report(log: PaceLog, target: float = 1.0) -> dict:
    return pace_report(log.figures()["segments"], target)


def test_a_run_that_keeps_real_time_is_kept():
    r = report(log_of([(1000, 0.01)]))
    assert r["kept"] and r["slow"] == [] and r["achieved"] == pytest.approx(1.0) and r["late_s"] == pytest.approx(0)


def test_a_stall_is_found_where_it_was_and_by_how_much():
    """Two seconds of sim time at a third of real time, at t = 3 to 5 s, in ten."""
    r = report(log_of([(300, 0.01), (200, 0.03), (500, 0.01)]))
    assert not r["kept"] and r["slow_stretches"] == 1
    (slow,) = r["slow"]
    assert (slow["from_s"], slow["to_s"]) == (3.0, 5.0) and slow["pace"] == pytest.approx(1 / 3, abs=1e-3)
    # 10 sim s in 14 wall s (the first sample is one tick in: 9.99 in 13.98)
    assert r["late_s"] == pytest.approx(4.0, abs=0.01) and r["achieved"] == pytest.approx(10 / 14, abs=1e-3)
    assert "did not keep real time: 0.71x of it, 4.0 s late" in pace_line(r)
    assert "from t = 3 to 5 s of sim time, at 0.33x" in pace_line(r)


def test_a_pause_is_not_slowness():
    r = report(log_of([(1000, 0.01)], pause_at=500 * TICK_NS))
    assert r["kept"] and r["achieved"] == pytest.approx(1.0, abs=1e-3)


def test_a_pace_above_real_time_is_judged_against_its_own_target():
    """``--rtf 4``: 2 sim s per wall s is half of it."""
    r = report(log_of([(1000, 0.005)]), target=4.0)
    assert not r["kept"] and r["achieved"] == pytest.approx(2.0) and r["slow"][0]["pace"] == pytest.approx(2.0)
    assert "did not keep its pace of 4 sim s per wall s: 0.50x of it" in pace_line(r)
    assert report(log_of([(1000, 0.005)]), target=2.0)["kept"]


def test_the_wall_time_of_a_sim_time_is_read_off_the_log():
    segments = log_of([(300, 0.01), (200, 0.03), (500, 0.01)]).figures()["segments"]
    assert wall_at(segments, 3.0) == pytest.approx(103.0) and wall_at(segments, 4.0) == pytest.approx(106.0)
    assert wall_at(segments, 4.05) == pytest.approx(106.15)
    with pytest.raises(ValueError, match="sim time 11 s is not in the pace log"):
        wall_at(segments, 11.0)

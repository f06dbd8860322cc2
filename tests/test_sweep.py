"""Sweep files, the runs they make, their keys, the table and the plots (no Dask, no run)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from choirbot.cli import main as cli
from choirbot.core.scenario import load_scenario
from choirbot.sweep.plots import BINS, _groups, plot_sweep
from choirbot.sweep.spec import SweepError, build_scenario, load_sweep
from choirbot.sweep.table import append_row, read_rows, row_of, write_table
from choirbot.sweep.version import code_version

ROOT = Path(__file__).resolve().parents[1]
HEXAGON = ROOT / "choirbot_examples" / "scenarios" / "hexagon.yaml"
EXAMPLE = ROOT / "choirbot_examples" / "sweeps" / "formation_seeds.yaml"


def sweep_file(tmp_path: Path, **fields) -> Path:
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump({"scenario": str(HEXAGON), **fields}, sort_keys=False))
    return path


def test_the_example_makes_sixty_runs_each_the_flagship_with_its_values():
    sweep = load_sweep(EXAMPLE)
    runs = sweep.runs("v1")
    assert len(runs) == 60 and len({r.key for r in runs}) == 60
    assert [tuple(r.values.items()) for r in runs[:2]] == [
        (("guidance.parameters.gain", 0.05), ("initial.perturbation.seed", 1)),
        (("guidance.parameters.gain", 0.05), ("initial.perturbation.seed", 2)),
    ]
    sweep.check(runs)
    built = build_scenario(runs[21].scenario, sweep.folder)  # gain 0.1, seed 2
    alone = load_scenario(HEXAGON, seed=2)
    np.testing.assert_array_equal(built.initial_positions, alone.initial_positions)
    assert built.guidance.parameters["gain"] == 0.1 and runs[21].options == {"plots": False, "layout": "single",
                                                                             "duration": 60}  # fmt: skip
    assert sweep.scenario["guidance"]["parameters"]["gain"] == 0.1  # the sweep's own document is untouched


def test_keys_change_with_the_scenario_the_options_the_repeat_and_the_code(tmp_path):
    path = sweep_file(tmp_path, vary={"initial.perturbation.seed": [1, 2]}, repeats=2, options={"duration": 5})
    runs = load_sweep(path).runs("v1")
    assert [(r.values["initial.perturbation.seed"], r.repeat) for r in runs] == [(1, 0), (1, 1), (2, 0), (2, 1)]
    assert len({r.key for r in runs}) == 4
    assert [r.key for r in load_sweep(path).runs("v1")] == [r.key for r in runs]  # the same sweep, the same keys
    assert not {r.key for r in load_sweep(path).runs("v2")} & {r.key for r in runs}
    path = sweep_file(tmp_path, vary={"initial.perturbation.seed": [1, 2]}, repeats=2, options={"duration": 6})
    assert not {r.key for r in load_sweep(path).runs("v1")} & {r.key for r in runs}


def test_ranges_linspace_and_a_random_sample_drawn_again_the_same(tmp_path):
    path = sweep_file(tmp_path, vary={"initial.perturbation.seed": {"range": [10, 20, 5]},
                                      "guidance.parameters.gain": {"linspace": [0.1, 0.3, 3]}})  # fmt: skip
    assert [tuple(r.values.values()) for r in load_sweep(path).runs("v")] == [
        (10, 0.1), (10, 0.2), (10, 0.3), (15, 0.1), (15, 0.2), (15, 0.3)]  # fmt: skip
    path = sweep_file(tmp_path, combine="random", samples=50, seed=4,
                      vary={"guidance.parameters.gain": {"uniform": [0.05, 0.2]},
                            "options.layout": ["single", "per-agent"]})  # fmt: skip
    runs = load_sweep(path).runs("v")
    gains = [r.values["guidance.parameters.gain"] for r in runs]
    assert len(runs) == 50 and all(0.05 <= g < 0.2 for g in gains) and len(set(gains)) == 50
    assert {r.options["layout"] for r in runs} == {"single", "per-agent"}
    assert [r.values for r in load_sweep(path).runs("v")] == [r.values for r in runs]


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"vary": {"guidence.parameters.gain": [1]}}, r"'guidence' is not a scenario field"),
        ({"vary": {"graph.adjacency.x": [1]}}, r"graph.adjacency is \[\[0, 1"),
        ({"vary": {"guidance.parameters.gian": [0.2]}}, r"run 0 \(guidance.parameters.gian = 0.2, repeat 0\).*gian"),
        ({"vary": {"guidance.parameters.gain": [0.1, -1]}}, r"run 1 \(guidance.parameters.gain = -1.*gain"),
        ({"vary": {"N": [7]}}, r"run 0 \(N = 7"),
        ({"vary": {"initial.perturbation.seed": {"range": [1.5, 3]}}}, r"whole numbers \(floats: linspace\)"),
        ({"vary": {"initial.perturbation.seed": {"range": [3, 1]}}}, r"holds no value"),
        ({"vary": {"guidance.parameters.gain": {"uniform": [0, 1]}}}, r"uniform .* needs combine: random"),
        ({"vary": {"guidance.parameters.gain": []}}, r"an empty list"),
        ({"vary": {"options.gui": [True]}}, r"gui is not for a sweep"),
        ({"vary": {"options.layuot": ["single"]}}, r"unknown runner option 'layuot'"),
        ({"options": {"duration": -1}}, r"options: --duration must be positive"),
        ({"combine": "random"}, r"samples must be a whole number"),
        ({"combine": "grid"}, r"combine must be one of \['product', 'random'\]"),
        ({"repeat": 2}, r"unknown field\(s\) \['repeat'\]"),
        ({"scenario": "nowhere.yaml"}, r"cannot read .*nowhere.yaml"),
    ],
)
def test_bad_sweeps_are_named_errors_before_any_run(tmp_path, capsys, fields, message):
    path = sweep_file(tmp_path, **fields)
    assert cli(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {path}") and len(err.splitlines()) == 1
    assert __import__("re").search(message, err), err
    assert not (tmp_path / "out").exists()  # nothing started, nothing written


def test_the_code_version_follows_the_law_beside_the_scenario(tmp_path):
    assert code_version() == code_version()
    (tmp_path / "law.py").write_text("GAIN = 1\n")
    before = code_version(tmp_path)
    assert before != code_version()
    (tmp_path / "law.py").write_text("GAIN = 2\n")
    assert code_version(tmp_path) != before


def test_rows_are_kept_as_they_come_and_the_table_holds_the_latest_of_each(tmp_path):
    metrics = {"complete": True, "converged": True, "convergence_time_s": 10.45, "final_max_edge_error_m": 0.045,
               "min_pairwise_distance_m": 1.76, "sim_time_s": 12.45, "wall_time_s": 4.5,
               "performance": {"real_time_factor": 4.9}, "end_reason": "converged"}  # fmt: skip
    row = {**row_of(metrics, "max_edge_error_m"), "run": 0, "repeat": 0, "key": "a", "values": {"x.gain": 0.1}}
    assert row["outcome"] == "converged" and row["failure_reason"] == "" and row["real_time_factor"] == 4.9
    late = row_of({"complete": False, "end_reason": "agent_2 died"}, "max_edge_error_m")
    assert late["outcome"] == "failed" and late["failure_reason"] == "agent_2 died"
    append_row(tmp_path, {**late, "run": 1, "repeat": 0, "key": "b", "values": {"x.gain": "mixed"}})
    append_row(tmp_path, {**row, "wall_time_s": 9.9})
    append_row(tmp_path, row)  # the same run again, later: it wins
    with open(tmp_path / "rows.jsonl", "a") as f:
        f.write('{"key": "c", "outco')  # a line cut short by a kill
    rows = read_rows(tmp_path)
    assert list(rows) == ["b", "a"] and rows["a"]["wall_time_s"] == 4.5
    parquet, csv = write_table(tmp_path, [rows["a"], rows["b"]], ["x.gain"])
    table = pq.read_table(parquet).to_pylist()
    assert [r["x.gain"] for r in table] == ["0.1", "mixed"]  # a column of mixed kinds is kept as text
    assert table[0]["converged"] is True and table[1]["outcome"] == "failed"
    assert csv.read_text().splitlines()[0].startswith('"run","repeat","x.gain","key","outcome"')
    written = plot_sweep(tmp_path, [rows["a"], rows["b"]], ["x.gain"])
    assert [p.name for p in written] == ["success_rate.png", "convergence_times.png", "final_metric.png"]


def test_plots_bin_a_continuous_value_and_skip_what_has_no_data(tmp_path):
    rng = np.random.default_rng(1)
    gains = rng.uniform(0.05, 0.2, 40)
    rows = [{"run": i, "values": {"gain": float(g)}, "converged": bool(g < 0.15), "outcome": "not converged",
             "convergence_time_s": None, "final_metric": None} for i, g in enumerate(gains)]  # fmt: skip
    written = plot_sweep(tmp_path, rows, ["gain"])
    assert [p.name for p in written] == ["success_rate.png"]
    labels, groups = _groups([r["values"]["gain"] for r in rows])
    assert len(groups) == BINS and sorted(i for g in groups for i in g) == list(range(40))
    assert labels[0].startswith("0.05") and _groups([1, "a", 1]) == (["1", "a"], [[0, 2], [1]])


def test_a_combination_given_twice_is_refused_and_a_random_draw_is_a_run_of_its_own(tmp_path):
    path = sweep_file(tmp_path, vary={"initial.perturbation.seed": [1, 2, 1]})
    with pytest.raises(SweepError, match=r"run 2 \(initial.perturbation.seed = 1, repeat 0\) is run 0 .* again"):
        load_sweep(path).runs("v")
    path = sweep_file(tmp_path, combine="random", samples=30, vary={"initial.perturbation.seed": [1, 2]})
    runs = load_sweep(path).runs("v")
    assert len({r.key for r in runs}) == 30 and {r.values["initial.perturbation.seed"] for r in runs} == {1, 2}


def test_sets_of_options_are_varied_whole_and_each_checked(tmp_path):
    """``vary: options``: options that go together (a fault and its time), or that
    exclude each other (two faults), as the soak's sweep varies them."""
    faults = [{}, {"kill_agent": 2, "at": 1.5}, {"kill_simulator": True, "at": 2.0}]
    path = sweep_file(tmp_path, vary={"options": faults, "options.layout": ["single", "per-agent"]},
                      options={"duration": 4})  # fmt: skip
    runs = load_sweep(path).runs("v1")
    assert [r.options for r in runs[2:4]] == [
        {"plots": False, "duration": 4, "kill_agent": 2, "at": 1.5, "layout": "single"},
        {"plots": False, "duration": 4, "kill_agent": 2, "at": 1.5, "layout": "per-agent"},
    ]
    load_sweep(path).check(runs)
    rows = [{"run": r.index, "repeat": 0, "values": dict(r.values), **row_of({"complete": True}, None)} for r in runs]
    parquet, _ = write_table(tmp_path, rows, ["options", "options.layout"])
    assert pq.read_table(parquet).column("options").to_pylist()[2] == '{"at": 1.5, "kill_agent": 2}'
    with pytest.raises(SweepError, match="vary: options: give a list of mappings of runner options"):
        load_sweep(sweep_file(tmp_path, vary={"options": [{"kill_agent": 2}, 3]}))
    with pytest.raises(SweepError, match="unknown runner option 'kill_agnet'"):
        load_sweep(sweep_file(tmp_path, vary={"options": [{"kill_agnet": 2}]}))
    both = sweep_file(tmp_path, vary={"options": [{"kill_agent": 2, "kill_simulator": True}]})
    with pytest.raises(SweepError, match="one fault a run: --kill-agent and --kill-simulator were given"):
        load_sweep(both).check(load_sweep(both).runs("v1"))


def test_the_soak_sweep_plans_every_run():
    sweep = load_sweep(ROOT / "choirbot_examples" / "sweeps" / "soak.yaml")
    runs = sweep.runs("v1")
    sweep.check(runs)
    assert len(runs) == 100 and {r.options.get("layout") for r in runs} == {"single", "per-agent", "per-node"}

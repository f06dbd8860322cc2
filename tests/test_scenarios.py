"""Scenario files, graphs and the laws they name: every field checked, errors that name it."""

import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from choirbot.core import graphs
from choirbot.core.formation import rigidity
from choirbot.core.naming import agent_index, agent_namespace
from choirbot.core.parameters import LawParameter, resolve_parameters
from choirbot.core.scenario import FORMATION_LAW, load_scenario, save_scenario, scenario_from_dict, seed_hexagon
from choirbot.core.shapes import hexagon_corners
from choirbot.errors import ScenarioError
from choirbot.runner.laws import resolve_law

SCENARIOS = Path(__file__).resolve().parents[1] / "choirbot_examples" / "scenarios"
FORMATION = "guidance: {class: 'choirbot.guidance:FormationControlGuidance'}"
HEXAGON = "target: {hexagon: {side: 3.0}}\n"
PAIR = "N: 2\ngraph: ring\ninitial: {positions: [[0, 0], [1, 0]]}\n"


def resolved(path_or_text, **kwargs):
    """A scenario from a file (or YAML text) with its law resolved."""
    if isinstance(path_or_text, Path):
        sc = load_scenario(path_or_text, **kwargs)
    else:
        sc = scenario_from_dict(yaml.safe_load(path_or_text))
    resolve_law(sc)
    return sc


def test_default_scenario_file_is_the_seed_hexagon():
    from_file = resolved(SCENARIOS / "hexagon.yaml")
    seed = seed_hexagon()
    np.testing.assert_array_equal(from_file.adjacency, seed.adjacency)
    np.testing.assert_allclose(from_file.parameter("weights"), seed.parameter("weights"), atol=1e-12)
    np.testing.assert_array_equal(from_file.initial_positions, seed.initial_positions)
    assert (from_file.guidance.parameters["gain"], from_file.rate_hz, from_file.tolerance_m) == (0.1, 100.0, 0.05)
    other = load_scenario(SCENARIOS / "hexagon.yaml", side=4.0, seed=7)
    np.testing.assert_array_equal(other.initial_positions, seed_hexagon(4.0, 7).initial_positions)


def test_the_rigid_variant_is_rigid():
    rigid = resolved(SCENARIOS / "hexagon_rigid.yaml")
    assert rigidity(rigid.target, rigid.parameter("weights")) == {"rank": 9, "required": 9, "edges": 10, "rigid": True}


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            f"{HEXAGON}graph: {{edges: [[0, 9]]}}\ninitial: {{perturbation: {{seed: 1}}}}\n{FORMATION}",
            "graph.edges entry [0, 9] must be two different agent ids in 0..5",
        ),
        (
            "target: {hexagon: {side: 3.0}}\ngraph: {adjacency: [[0, 1], [1, 0]]}\ninitial: {perturbation: {}}",
            "graph.adjacency must be 6 x 6 (N = 6), got shape (2, 2)",
        ),
        ("N: 5\ntarget: {hexagon: {side: 3.0}}", "N = 5 but target has 6 positions"),
        ("target: {hexagon: {side: -3}}", "target.hexagon.side (L) must be a positive number of metres, got -3.0"),
        (
            f"target: {{positions: [[0, 0], [1, 0]]}}\ngraph: {{edges: [[0, 1]]}}\n"
            f"initial: {{positions: [[0, 0], [0.1, 0]]}}\n{FORMATION}",
            "initial.positions of agent_0 and agent_1 are 0.100 m apart",
        ),
        ("colour: red", "unknown field(s) ['colour']"),
        ("gain: 0.1\nN: 3", "a scenario names its law now"),
        ("target: {hexagon: 3}", "'target.hexagon' must be a mapping, got 3"),
        ("target: {hexagon: {side: 3}, positions: [[0, 0]]}", "target must hold exactly one of ['grid', 'hexagon'"),
        ("target: {grid: {rows: 2.9, cols: 3, spacing: 1}}", "target.grid.rows must be an integer, got 2.9"),
        (
            f"{HEXAGON}graph: ring\ninitial: {{perturbation: {{amplitude: 0.01}}}}",
            "initial.perturbation: unknown field(s) ['amplitude']; expected some of ['amplitude_m', 'seed']",
        ),
        (
            f"{HEXAGON}graph: ring\ninitial: {{perturbation: {{amplitude_m: -1}}}}",
            "initial.perturbation.amplitude_m must not be negative, got -1.0",
        ),
        (
            "N: 2\ngraph: ring\ninitial: {perturbation: {}, positions: [[0, 0], [1, 0]]}",
            "initial must hold exactly one of ['perturbation', 'positions']",
        ),
        (
            f"{HEXAGON}graph: ring\ninitial: {{positions: [[0, 0], [1, 0]]}}",
            "target has 6 positions but initial.positions has 2 positions",
        ),
        ("N: 2\ngraph: {adjacency: [[0, 0.5], [1, 0]]}", "adjacency entries must be 0 or 1, got adjacency[0][1] = 0.5"),
        ("N: 3\ngraph: {edges: [[true, 2]]}", "graph.edges entry [True, 2] must be two different agent ids in 0..2"),
        ("N: 3\ngraph: {random: {p: 0.5, sed: 1}}", "graph.random: unknown field(s) ['sed']"),
        ("target: {hexagon: {side: 3.0}}\ngraph: {edges: 5}", "'graph' is malformed"),
        ("target: {hexagon: {side: 3.0}}\ngraph: {tree: true}", "graph must hold one of ['adjacency', 'edges'"),
        ("N: 4\ngraph: {random: {p: 0.0}}", "graph.random.p must be in (0, 1], got 0.0"),
        (
            "target: {hexagon: {side: 3.0}}\ngraph: {edges: [[0, 1]]}\ninitial: {perturbation: {seed: x}}",
            "initial.perturbation.seed must be an integer, got 'x'",
        ),
        (
            "N: 1\ngraph: ring\ninitial: {positions: [[0, 0]]}\n" + FORMATION,
            "a team needs at least 2 robots, got N = 1",
        ),
        (f"{PAIR}{FORMATION}\nname: a/b", "name must be letters, digits, '_', '-' or '.' (a folder name), got 'a/b'"),
        (f"{PAIR}{FORMATION}\nrobot: [a]", "robot must be one of ['crazyflie', 'double_integrator', 'single_int"),
        (
            "N: 2\ngraph: ring\ninitial: {perturbation: {seed: 1}}",
            "perturbs the target, but it has no target",
        ),
        ("N: 2\ngraph: ring\ninitial: {positions: [[0, 0], [1, 0]]}", "missing field 'guidance'"),
        (
            "N: 2\ngraph: ring\ninitial: {positions: [[0, 0], [1, 0]]}\nguidance: {class: Formation}",
            "guidance.class must be 'module:Class' (or 'file.py:Class'), got 'Formation'",
        ),
        (
            f"{PAIR}{FORMATION}\nrobot: rover",
            "robot must be one of ['crazyflie', 'double_integrator', 'single_integrator', 'turtlebot3_burger'], "
            "or a module:Name reference to a RobotModel (docs/writing-a-robot.md), got 'rover'",
        ),
        (
            f"{PAIR}{FORMATION}\nrobot: single_integrator\nsimulator_mode: dynamic",
            "simulator_mode must be one of ['integrator'] for single_integrator, got 'dynamic'",
        ),
        (
            f"{PAIR}{FORMATION}\nrobot: single_integrator\n"
            "controller: {class: 'choirbot.controller:UnicycleVelocityController'}",
            "a single_integrator takes the guidance's velocity itself: give it no controller",
        ),
        (
            f"{PAIR}{FORMATION}\ncontroller: none",
            "a turtlebot3_burger needs a controller (it takes cmd_vel)",
        ),
        (
            f"{PAIR.replace('ring', '{ring: true, time_varying: {p: 1.5}}')}{FORMATION}",
            "graph.time_varying.p must be in (0, 1], got 1.5",
        ),
        (f"{PAIR}{FORMATION}\nsafety: {{distance_m: 0.1}}", "safety.distance_m (0.1 m) is less than two footprint"),
        (f"{PAIR}{FORMATION}\nsafety: {{sensing_radius_m: 0.2}}", "safety.sensing_radius_m (0.2 m) must exceed"),
        (f"{PAIR}{FORMATION}\nsafety: {{gain: -1}}", "safety.gain must be a positive number, got -1"),
        (f"{PAIR}{FORMATION}\nsafety: {{radius: 1}}", "safety: unknown field(s) ['radius']"),
        (f"{PAIR}{FORMATION}\nsafety: yes please", "'safety' must be a mapping, got 'yes please'"),
        (f"{PAIR}{FORMATION}\nenable_stamped_cmd_vel: 1", "enable_stamped_cmd_vel must be true or false, got 1"),
        (
            f"{PAIR}robot: single_integrator\ncontroller: none\n{FORMATION}\nenable_stamped_cmd_vel: true",
            "enable_stamped_cmd_vel is for robots that take cmd_vel; a single_integrator takes velocity",
        ),
        (f"{PAIR}{FORMATION}\npose_source: gps", "pose_source must be one of ['odom', 'mocap', 'ground_truth']"),
        (f"{PAIR}{FORMATION}\nwatchdog: {{timeout_s: 0}}", "watchdog.timeout_s must be positive, got 0"),
        (f"{PAIR}{FORMATION}\nwatchdog: {{after: 1}}", "watchdog: unknown field(s) ['after']"),
        (
            f"{PAIR}robot: double_integrator\ncontroller: none\n{FORMATION}\nwatchdog: on",
            "watchdog: a double_integrator cannot be stopped by a zero command",
        ),
    ],
)
def test_invalid_scenario_files_name_the_file_and_field(tmp_path, text, message):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    assert str(err.value).startswith(f"{path}: ")
    assert message in str(err.value)


def test_saved_scenario_reads_back_the_same(tmp_path):
    original = resolved(SCENARIOS / "hexagon_rigid.yaml", side=2.5, seed=3)
    again = resolved(save_scenario(original, tmp_path / "s.yaml"))
    for name in ("adjacency", "initial_positions", "initial_yaws", "target"):
        np.testing.assert_array_equal(getattr(again, name), getattr(original, name))
    assert again.guidance.parameters == original.guidance.parameters
    assert again.controller.parameters == original.controller.parameters
    assert (again.tolerance_m, again.name, again.rate_hz) == (0.02, "hexagon_rigid", 100.0)


def test_a_large_team_s_graph_is_saved_as_its_edges_and_reads_back_the_same(tmp_path):
    """An adjacency matrix is N squared numbers (a million for 1,000 robots: seconds
    to read in every process); beyond LARGEST_MATRIX agents an undirected graph is
    saved as its edges, a small one as its matrix still."""
    large = resolved(SCENARIOS / "large_team.yaml")
    path = save_scenario(large, tmp_path / "large.yaml")
    doc = yaml.safe_load(path.read_text())
    assert list(doc["graph"]) == ["edges"] and len(doc["graph"]["edges"]) == large.adjacency.sum() // 2
    np.testing.assert_array_equal(resolved(path).adjacency, large.adjacency)
    assert path.stat().st_size < 200_000  # the positions and the edges, not N x N of anything
    small = yaml.safe_load(save_scenario(resolved(SCENARIOS / "hexagon.yaml"), tmp_path / "small.yaml").read_text())
    assert list(small["graph"]) == ["adjacency"]


def test_pose_source_and_watchdog_read_back(tmp_path):
    pair = f"{PAIR}target: {{positions: [[0, 0], [1, 0]]}}\n{FORMATION}"
    assert (resolved(pair).pose_source, resolved(pair).watchdog_s) == ("odom", None)
    assert resolved(f"{pair}\nwatchdog: on").watchdog_s == 0.25
    given = resolved(f"{pair}\npose_source: mocap\nwatchdog: {{timeout_s: 0.5}}")
    again = resolved(save_scenario(given, tmp_path / "s.yaml"))
    assert (again.pose_source, again.watchdog_s) == ("mocap", 0.5)


def test_safety_defaults_and_reads_back(tmp_path):
    """``safety: on`` takes the defaults (three footprint radii, the gain left to the
    filter, which takes Robotarium's for velocities, a 1 m sensor); a saved scenario
    keeps what it was given; ``off`` (the default) is none."""
    pair = f"{PAIR}target: {{positions: [[0, 0], [1, 0]]}}\n{FORMATION}"
    on = resolved(f"{pair}\nsafety: on")
    assert (on.safety.distance_m, on.safety.gain, on.safety.sensing_radius_m) == (0.315, None, 1.0)
    given = resolved(f"{pair}\nsafety: {{distance_m: 0.4, gain: 10}}")
    again = resolved(save_scenario(given, tmp_path / "s.yaml"))
    assert vars(again.safety) == vars(given.safety) == {"distance_m": 0.4, "gain": 10, "sensing_radius_m": 1.0}
    assert resolved(pair).safety is None


def test_generated_team_scenario_files():
    for text, n in (
        (f"target: {{polygon: {{n: 24, side: 1.0}}}}\ngraph: generated\n"
         f"initial: {{perturbation: {{seed: 2, amplitude_m: 0.2}}}}\n{FORMATION}", 24),
        (f"target: {{grid: {{rows: 10, cols: 10, spacing: 1.0}}}}\ngraph: generated\n"
         f"initial: {{perturbation: {{seed: 3, amplitude_m: 0.2}}}}\n{FORMATION}", 100),
    ):  # fmt: skip
        sc = resolved(text)
        assert sc.n == n
        assert rigidity(sc.target, sc.parameter("weights"))["rigid"]


def test_ring_complete_and_seeded_random_graphs():
    np.testing.assert_array_equal(graphs.ring(4), [[0, 1, 0, 1], [1, 0, 1, 0], [0, 1, 0, 1], [1, 0, 1, 0]])
    assert graphs.complete(5).sum() == 20 and not np.diag(graphs.complete(5)).any()
    a, b = graphs.random_connected(12, 0.25, seed=4), graphs.random_connected(12, 0.25, seed=4)
    np.testing.assert_array_equal(a, b)
    assert graphs.is_connected(a) and np.array_equal(a, a.T) and not np.diag(a).any()
    assert not np.array_equal(a, graphs.random_connected(12, 0.25, seed=5))
    with pytest.raises(ScenarioError, match=re.escape("no connected graph of N = 30 with p = 0.01")):
        graphs.random_connected(30, 0.01, seed=0)


def test_time_varying_edges_are_symmetric_repeatable_and_as_likely_as_asked():
    n, p, seed = 6, 0.8, 3
    complete = graphs.complete(n)
    up = 0
    for k in range(500):
        active = {i: graphs.active_in_neighbors(i, graphs.neighbors(complete, i)[0], n, k, p, seed) for i in range(n)}
        assert all(i in active[j] for i in range(n) for j in active[i])  # both ends agree
        up += sum(len(v) for v in active.values())
        assert active[0] == graphs.active_in_neighbors(0, list(range(1, n)), n, k, p, seed)  # same draw again
    assert up / (500 * n * (n - 1)) == pytest.approx(p * p, abs=0.02)  # both ends must draw it up
    assert graphs.active_in_neighbors(0, [1, 2], n, 7, 1.0, seed) == [1, 2]


def test_law_parameters_are_checked_completed_and_named():
    class Law:
        gain = LawParameter(1.0, "k (1/s)", positive=True)
        offsets = LawParameter(kind="matrix", columns=2, description="offsets (m)")
        row = LawParameter(kind="floats", per_agent=True, description="a row each")

    sc = seed_hexagon()
    specs = {k: v for k, v in vars(Law).items() if isinstance(v, LawParameter)}
    good = {"offsets": [[0, 0]] * 6, "row": [[1.0, 2.0]] * 6}
    assert resolve_parameters(specs, good, sc, "guidance.parameters") == {"gain": 1.0, **good}
    for given, message in (
        (
            {**good, "gian": 2},
            "guidance.parameters: unknown parameter(s) ['gian']; this class takes: gain, offsets, row",
        ),
        ({"row": good["row"]}, "guidance.parameters.offsets is missing (offsets (m))"),
        ({**good, "gain": -1}, "guidance.parameters.gain must be positive, got -1"),
        ({**good, "gain": "fast"}, "guidance.parameters.gain must be a number, got 'fast'"),
        ({**good, "offsets": [[0, 0, 0]] * 6}, "guidance.parameters.offsets must be a list of rows of 2 numbers"),
        ({**good, "row": [[1.0]] * 5}, "guidance.parameters.row must hold one value per agent (N = 6)"),
        ({**good, "row": [[1.0]] * 5 + [[float("nan")]]}, "guidance.parameters.row[5] must hold finite numbers"),
    ):
        with pytest.raises(ScenarioError, match=re.escape(message)):
            resolve_parameters(specs, given, sc, "guidance.parameters")


LAW = """
from choirbot.guidance import DistributedControlGuidance, LawParameter


class Still(DistributedControlGuidance):
    speed = LawParameter(0.0, "m/s")

    def evaluate_velocity(self, neigh_data):
        return [self.speed, 0.0, 0.0]
"""


BROKEN_METRIC = """

from choirbot.guidance import Convergence

Still.convergence = Convergence("broken", "broken_m", lambda positions, scenario: 1 / 0, tolerance_m=0.1)
"""


def scenario_naming(tmp_path: Path, cls: str, extra: str = "") -> Path:
    path = tmp_path / "s.yaml"
    path.write_text(
        f"N: 2\nrobot: single_integrator\ngraph: ring\ninitial: {{positions: [[0, 0], [1, 0]]}}\n"
        f"guidance: {{class: '{cls}'{extra}}}\n"
    )
    return path


def test_a_law_is_found_next_to_its_scenario_and_saved_by_its_path(tmp_path):
    (tmp_path / "mylaw.py").write_text(LAW)
    sc = load_scenario(scenario_naming(tmp_path, "mylaw:Still", ", parameters: {speed: 0.5}"))
    law = resolve_law(sc)
    assert law.guidance.__name__ == "Still" and law.controller is None and law.convergence is None
    assert sc.guidance.cls == f"{tmp_path / 'mylaw.py'}:Still" and sc.guidance.parameters == {"speed": 0.5}
    elsewhere = tmp_path / "results"
    elsewhere.mkdir()
    again = load_scenario(save_scenario(sc, elsewhere / "scenario.yaml"))
    assert resolve_law(again).guidance is law.guidance  # the same file, imported once


@pytest.mark.parametrize(
    ("cls", "law_file", "message"),
    [
        ("nolaw:Still", None, "guidance.class 'nolaw:Still': no nolaw.py next to the scenario"),
        ("mylaw:Moving", LAW, "mylaw.py) has no Moving"),
        ("mylaw:LawParameter", LAW, "is not a DistributedControlGuidance"),
        ("mylaw:Still", LAW + "\n1 / 0\n", "importing mylaw failed: ZeroDivisionError: division by zero"),
        ("mylaw:Still", LAW.replace('speed = LawParameter(0.0, "m/s")', 'N = LawParameter(0, "n")'),
         "declares parameter(s) ['N']: the toolbox's nodes use those names"),
        ("mylaw:Still", LAW.replace('speed = LawParameter(0.0, "m/s")', 'publishers = LawParameter(0, "n")'),
         "declares parameter(s) ['publishers']"),
        ("mylaw:Still", LAW + BROKEN_METRIC, "convergence.metric, on the start positions, failed: ZeroDivisionError"),
        ("mylaw:Still", LAW + BROKEN_METRIC.replace("1 / 0", "0.0").replace("tolerance_m=0.1", "0.1, goal=len"),
         "convergence.goal, on the start positions, failed: TypeError"),
        ("choirbot.guidance:Nope", None, "has no Nope"),
    ],
)  # fmt: skip
def test_a_law_that_cannot_be_used_is_named(tmp_path, cls, law_file, message):
    if law_file is not None:
        (tmp_path / "mylaw.py").write_text(law_file)
    sc = load_scenario(scenario_naming(tmp_path, cls))
    with pytest.raises(ScenarioError, match=re.escape(message)):
        resolve_law(sc)


def test_the_formation_law_derives_its_distances_and_checks_them():
    sc = seed_hexagon()
    sc.guidance.parameters.pop("weights")
    resolve_law(sc)
    np.testing.assert_allclose(sc.parameter("weights"), seed_hexagon().parameter("weights"), atol=1e-12)
    sc.guidance.parameters["weights"][0][1] = 2.0  # no longer symmetric
    with pytest.raises(ScenarioError, match=re.escape("weights must be symmetric: weights[0][1] = 2.0")):
        resolve_law(sc)
    sc.guidance.parameters["weights"][0] = [0.0, 3.0]  # a row too short: named before the law's own check
    with pytest.raises(ScenarioError, match=re.escape("guidance.parameters.weights[0] must hold 6 numbers (N = 6")):
        resolve_law(sc)
    sc.target, sc.guidance.parameters = None, {}
    with pytest.raises(
        ScenarioError, match=re.escape("weights (desired distances) is missing, and there is no target")
    ):
        resolve_law(sc)
    assert hexagon_corners(3.0).shape == (6, 3)


def test_per_agent_rows_of_the_wrong_length_are_named_before_the_run():
    """Rows of 3 distances for N = 5 used to pass, and fail at t = 0 inside the law."""
    from choirbot.core.parameters import LawParameter

    scenario = scenario_from_dict({
        "target": {"polygon": {"n": 5, "side": 2.0}}, "graph": "ring",
        "initial": {"perturbation": {"amplitude_m": 0.1}},
        "guidance": {"class": "choirbot.guidance:FormationControlGuidance", "parameters": {"weights": [[0, 2, 2]] * 5}},
    })  # fmt: skip
    with pytest.raises(ScenarioError, match=r"guidance.parameters.weights\[0\] must hold 5 numbers \(N = 5, one per"):
        resolve_law(scenario)
    goal = LawParameter(kind="floats", per_agent=True, length=2, description="a goal (m)")
    with pytest.raises(ScenarioError, match=r"goals\[1\] must hold 2 numbers, got 3: \[1, 2, 3\]"):
        goal.agent_values([[0, 0], [1, 2, 3]], 2, "goals")
    with pytest.raises(TypeError, match="length is for floats or a matrix"):
        LawParameter(1.0, length=2)


def test_a_time_varying_graph_switches_every_period_of_sim_time_whatever_the_rate(tmp_path):
    from choirbot.core.graphs import draw_number

    doc = {"target": {"hexagon": {"side": 3.0}}, "graph": {"ring": True, "time_varying": {"p": 0.5, "seed": 7}},
           "initial": {"perturbation": {"seed": 1}}, "guidance": {"class": FORMATION_LAW}}  # fmt: skip
    assert scenario_from_dict(doc).edge_period_s == 0.1  # unless given
    doc["graph"]["time_varying"]["period_s"] = 0.5
    sc = scenario_from_dict(doc)
    assert load_scenario(save_scenario(sc, tmp_path / "s.yaml")).edge_period_s == 0.5
    assert [draw_number(k, 100.0, 0.5) for k in (0, 49, 50, 99, 100)] == [0, 0, 1, 1, 2]
    assert [draw_number(k, 10.0, 0.5) for k in (0, 4, 5)] == [0, 0, 1]  # the same sim times at 10 Hz
    assert [draw_number(k, 10.0, 0.01) for k in (0, 1, 2)] == [0, 1, 2]  # at least one round
    doc["graph"]["time_varying"]["period_s"] = 0
    with pytest.raises(ScenarioError, match=r"graph.time_varying.period_s must be positive, got 0"):
        scenario_from_dict(doc)


def test_what_a_user_writes_is_what_errors_name(tmp_path):
    """The file's name in YAML errors and as the run's name, the field as written."""
    bad = tmp_path / "my_team.yaml"
    bad.write_text("robot: [\n")
    with pytest.raises(ScenarioError, match=r'in "' + re.escape(str(bad)) + '", line 2'):
        load_scenario(bad)
    doc = {"initial": {"positions": [[0, 0], [2, 0], [2, 2]]}, "guidance": {"class": FORMATION_LAW}}
    for graph, message in (("random", "graph: random needs its values, e.g. graph: {random: {p: 0.3, seed: 1}}"),
                           ("edges", "graph: edges needs its values")):  # fmt: skip
        with pytest.raises(ScenarioError, match=re.escape(message)):
            scenario_from_dict({**doc, "graph": graph})
    named = tmp_path / "my_team.yaml"
    named.write_text(yaml.safe_dump({**doc, "graph": "ring", "robot": "single_integrator"}))
    assert load_scenario(named).name == "my_team"  # no name: the file's
    with pytest.raises(ScenarioError, match=r"initial.positions of agent_0 and agent_1 are 0.000 m apart"):
        scenario_from_dict({**doc, "graph": "ring", "initial": {"positions": [[0, 0], [0, 0], [2, 2]]}})


OPTIMISATION_LAW = """
from choirbot.guidance import OptimizationGuidance


class Opt(OptimizationGuidance):
    pass
"""


@pytest.mark.parametrize(("robot", "top_speed"), [("single_integrator", 1.0), ("turtlebot3_burger", 0.22)])
def test_the_planner_drives_at_the_robot_model_s_top_speed_unless_told(tmp_path, robot, top_speed):
    (tmp_path / "opt.py").write_text(OPTIMISATION_LAW)
    path = scenario_naming(tmp_path, "opt:Opt")
    path.write_text(path.read_text().replace("robot: single_integrator", f"robot: {robot}"))
    sc = load_scenario(path)
    resolve_law(sc)
    assert sc.guidance.parameters["max_speed"] == top_speed == sc.model.max_speed
    path.write_text(path.read_text().replace("class: 'opt:Opt'", "class: 'opt:Opt', parameters: {max_speed: 0.1}"))
    told = load_scenario(path)
    resolve_law(told)
    assert told.guidance.parameters["max_speed"] == 0.1


def test_an_agent_s_name_is_read_back_as_it_is_written():
    assert agent_namespace(3) == "agent_3"  # the nodes' namespaces, and the keys of the results files
    assert [agent_index(agent_namespace(i)) for i in (0, 3, 12)] == [0, 3, 12]
    assert [agent_index(name) for name in ("cf0", "all", "agent_", "agent_3_guidance", "/agent_3")] == [None] * 5


def test_of_robots_that_would_overlap_the_first_pair_by_ids_is_named():
    """Robots 4 and 1 at one point, 2 and 5 just under two footprints apart (0.21 m for
    a Burger): the first pair by ids, (1, 4), is the one named; a little further, none is."""
    scenario = seed_hexagon()
    xy = scenario.initial_positions
    xy[4, :2] = xy[1, :2]
    xy[5, :2] = xy[2, :2] + [0.2099, 0.0]
    with pytest.raises(ScenarioError, match=r"initial.positions of agent_1 and agent_4 are 0.000 m apart"):
        scenario.validate()
    xy[4, :2] = xy[1, :2] + [0.0, 0.25]
    with pytest.raises(ScenarioError, match=r"agent_2 and agent_5 are 0.210 m apart: robots would overlap"):
        scenario.validate()
    xy[5, :2] = xy[2, :2] + [0.25, 0.0]
    scenario.validate()

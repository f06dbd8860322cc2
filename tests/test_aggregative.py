"""Aggregative gradient tracking (Li, Carnevale and Notarstefano, 2022) on ChoiRbot's
surveillance cost, judged by a centralised solver: the closed-form optimum against
``scipy.optimize.minimize`` on the same cost, and the robots' iterates, each talking to
its neighbours only, against that optimum."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

from choirbot.core import graphs
from choirbot.core.aggregative import Intruders, Surveillance, aggregative_tracking, metropolis_weights


def problem(seed: int, n: int, weights: tuple[float, float, float]) -> tuple[Surveillance, np.ndarray]:
    rng = np.random.default_rng(seed)
    intruders = rng.uniform(-3, 3, (n, 2))
    return Surveillance(rng.uniform(-1, 1, 2), *weights), intruders


@pytest.mark.parametrize("weights", [(1.0, 1.0, 0.0), (0.1, 0.1, 0.1), (1.0, 0.5, 2.0), (0.5, 2.0, 0.0)])
def test_the_closed_form_optimum_is_scipys(weights):
    cost, p = problem(1, 6, weights)
    found = minimize(lambda v: cost.total(p, v.reshape(6, 2)), np.zeros(12), method="BFGS", options={"gtol": 1e-10})
    np.testing.assert_allclose(cost.optimum(p), found.x.reshape(6, 2), atol=1e-6)


@pytest.mark.parametrize("graph", ["ring", "path", "random"])
def test_the_robots_iterates_reach_the_optimum_over_the_graph(graph):
    n = 6
    adjacency = {"ring": graphs.ring(n), "random": graphs.random_connected(n, 0.4, 3)}.get(graph)
    if graph == "path":
        adjacency = graphs._from_edges(n, [(i, i + 1) for i in range(n - 1)])
    cost, p = problem(2, n, (1.0, 1.0, 0.5))
    start = np.random.default_rng(0).uniform(-3, 3, (n, 2))
    x = aggregative_tracking(cost, Intruders(p), adjacency, start, stepsize=0.05, rounds=1000)
    np.testing.assert_allclose(x, cost.optimum(p), atol=1e-6)


def test_metropolis_weights_are_doubly_stochastic_and_local():
    adjacency = graphs.random_connected(7, 0.3, 5)
    w = metropolis_weights(adjacency)
    np.testing.assert_allclose(w.sum(axis=0), 1.0)
    np.testing.assert_allclose(w.sum(axis=1), 1.0)
    assert np.all(w[(adjacency == 0) & ~np.eye(7, dtype=bool)] == 0) and np.all(w >= 0)
    with pytest.raises(ValueError, match="undirected"):
        metropolis_weights(np.triu(np.ones((3, 3)), 1))


def test_bad_weights_are_named():
    with pytest.raises(ValueError, match=">= 0"):
        Surveillance(np.zeros(2), g_int=-1.0)
    with pytest.raises(ValueError, match="g_int \\+ g_shape"):
        Surveillance(np.zeros(2), g_int=0.0, g_tgt=1.0, g_shape=0.0)


def test_moving_intruders_are_tracked_with_a_lag_in_proportion_to_their_speed():
    cost, p = problem(2, 6, (1.0, 1.0, 0.5))
    start = np.random.default_rng(0).uniform(-3, 3, (6, 2))
    lags = []
    for radius in (0.5, 1.0):
        intruders = Intruders(p, radius, period_s=60.0)
        np.testing.assert_allclose(intruders.at(17.0).mean(axis=0), p.mean(axis=0), atol=1e-12)  # sigma* stays put
        x = aggregative_tracking(cost, intruders, graphs.ring(6), start, stepsize=0.05, rounds=1200, round_s=0.05)
        lags.append(np.linalg.norm(x - cost.optimum(intruders.at(1200 * 0.05)), axis=1).max())
    assert lags[1] < 0.02  # 1 m circles once a minute: the optimum moves at 7 cm/s
    assert lags[1] == pytest.approx(2 * lags[0], rel=1e-6)  # the tracking error is linear in the speed
    with pytest.raises(ValueError, match="radius must be >= 0"):
        Intruders(p, -1.0)

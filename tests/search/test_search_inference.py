"""Exact vectorised p against bn's variable elimination and logic sampling."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import bn
from search.core.errors import InputError
from search.core.goal import Goal
from search.paper.inference import success_grid


def _states(model, k, seed):
    rng = np.random.default_rng(seed)
    return [tuple(int(rng.integers(n)) for n in model.space.shape) for _ in range(k)]


@pytest.mark.parametrize("fixture", ["e1_model", "tower_model"])
def test_grid_equals_exact_query(request, fixture):
    model = request.getfixturevalue(fixture)
    grid = model.success_grid()
    assert grid.shape == model.space.shape
    for state in _states(model, 25, seed=1):
        evidence = model.assignment(state)
        want = bn.exact_query(model.network, {model.goal.variable: "1"}, evidence)
        assert grid[state] == pytest.approx(want, abs=1e-12)


def test_grid_with_evidence_equals_exact_query(tower_model):
    grid = tower_model.success_grid({"onTop_1": "1"})
    for state in _states(tower_model, 25, seed=2):
        evidence = tower_model.assignment(state) | {"onTop_1": "1"}
        want = bn.exact_query(tower_model.network, {"onTop_3": "1"}, evidence)
        assert grid[state] == pytest.approx(want, abs=1e-12)
    # Observing success of cube 1 can only help a tower whose cube-1 failure is terminal.
    assert not np.allclose(grid, tower_model.success_grid())


def test_marginal_grid_over_some_treatments(tower_model):
    net = tower_model.network
    over = ["xOff_1", "yOff_1", "dropOff_1"]
    grid = success_grid(net, Goal("onTop_2"), over)
    for state in itertools.product(*(range(len(net.levels(v))) for v in over)):
        ev = {v: net.levels(v)[k] for v, k in zip(over, state, strict=True)}
        assert grid[state] == pytest.approx(bn.exact_query(net, {"onTop_2": "1"}, ev), abs=1e-12)


def test_impossible_evidence_is_nan_not_zero(tower_model):
    net = tower_model.network
    cpts = {n: np.array(net.cpt(n)) for n in net.nodes}
    cpts["onTop_1"][0] = [1.0, 0.0]  # xOff_1 in its first interval: cube 1 always falls
    broken = bn.DiscreteBN(
        {n: net.parents(n) for n in net.nodes}, {n: net.levels(n) for n in net.nodes}, cpts
    )
    grid = success_grid(broken, Goal("onTop_3"), tower_model.treatments, {"onTop_1": "1"})
    assert np.isnan(grid[0]).all()
    assert not np.isnan(grid[1:]).any()


def test_logic_sampling_within_four_standard_errors(tower_model):
    rng = np.random.default_rng(3)
    grid = tower_model.success_grid()
    # States with p away from 0 and 1, so the binomial standard error is informative.
    mid = np.argwhere((grid > 0.2) & (grid < 0.8))[:4]
    assert len(mid) == 4
    for state in map(tuple, mid):
        res = tower_model.sampled_p(state, n=600_000, rng=rng)
        assert res.n_accepted > 150
        se = np.sqrt(grid[state] * (1 - grid[state]) / res.n_accepted)
        assert abs(res.p - grid[state]) < 4 * se


def test_query_errors(tower_model):
    with pytest.raises(InputError, match="unknown variable"):
        success_grid(tower_model.network, Goal("onTop_9"), ["xOff_1"])
    with pytest.raises(InputError, match="not a level"):
        tower_model.success_grid({"onTop_1": "2"})
    with pytest.raises(InputError, match="treatment"):
        tower_model.success_grid({"xOff_1": "(0.01,0.03]"})

"""The AND of latent causes (bn.fit_and_gate): EM recovers the product of the causes."""

import numpy as np
import pytest

import bn


def _data(n, seed, ax, ay):
    rng = np.random.default_rng(seed)
    x, y = rng.integers(0, len(ax), n), rng.integers(0, len(ay), n)
    gate = (rng.random(n) < 0.7).astype(int)
    child = (gate == 1) & (rng.random(n) < ax[x]) & (rng.random(n) < ay[y])
    levels = {
        "x": [f"x{i}" for i in range(len(ax))],
        "y": [f"y{i}" for i in range(len(ay))],
        "g": ["0", "1"],
        "c": ["0", "1"],
    }
    return (
        bn.DiscreteData.from_columns({"x": x, "y": y, "g": gate, "c": child.astype(int)}, levels),
        x,
        y,
        gate,
    )


def test_em_recovers_the_product_of_two_causes():
    ax, ay = np.linspace(0.3, 0.99, 5), np.linspace(0.98, 0.45, 4)
    data, x, y, gate = _data(300_000, 0, ax, ay)
    fit = bn.fit_and_gate(data, "c", ["g"], {"okX": ["x"], "okY": ["y"]})
    assert fit.converged and fit.iterations > 1
    prod = np.outer(fit.cpts["okX"][:, 1], fit.cpts["okY"][:, 1])
    np.testing.assert_allclose(prod, np.outer(ax, ay), atol=0.012)
    # support: the rows whose gate was open, per parent configuration of each cause
    np.testing.assert_array_equal(fit.support["okX"], np.bincount(x[gate == 1], minlength=5))
    np.testing.assert_array_equal(fit.support["okY"], np.bincount(y[gate == 1], minlength=4))
    for f in ("okX", "okY"):
        np.testing.assert_allclose(fit.cpts[f].sum(axis=-1), 1.0)


def test_the_child_is_the_deterministic_and():
    data, *_ = _data(2_000, 1, np.full(3, 0.8), np.full(2, 0.9))
    fit = bn.fit_and_gate(data, "c", ["g"], {"okX": ["x"], "okY": ["y"]})
    cpt = fit.child_cpt  # axes: g, okX, okY, c
    assert cpt.shape == (2, 2, 2, 2)
    for g, a, b in np.ndindex(2, 2, 2):
        assert cpt[g, a, b, 1] == float(g == a == b == 1)
        assert cpt[g, a, b].sum() == 1.0


def test_bad_calls_are_one_line_errors():
    data, *_ = _data(500, 2, np.full(3, 0.8), np.full(2, 0.9))
    with pytest.raises(bn.DataError, match="at least one latent cause"):
        bn.fit_and_gate(data, "c", ["g"], {})
    with pytest.raises(bn.DataError, match="must be new names"):
        bn.fit_and_gate(data, "c", ["g"], {"x": ["y"]})
    with pytest.raises(bn.DataError, match="binary with a level '1'"):
        bn.fit_and_gate(data, "x", [], {"okY": ["y"]})

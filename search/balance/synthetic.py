"""Synthetic towers that follow the balance model's own physics, for examples and tests.

A level tips when the centre of mass of the cubes above it passes a threshold that shrinks with
the drop height, with a logistic edge: what a balance model learns from them can be checked
against what made them, in a fraction of a second and without a simulator.
"""

from __future__ import annotations

import numpy as np

from search.balance.derived import compute, derived_variables

__all__ = ["EDGE", "SLOPE", "THRESHOLD", "physics_model", "towers"]

THRESHOLD = 0.024  # m: where a level tips at the lowest drop
SLOPE = 0.03  # m of threshold lost per m of drop height
EDGE = 0.0005  # m: width of the logistic edge


def towers(n: int, n_cubes: int, seed: int = 0):
    """``n`` towers of ``n_cubes``: offsets as the paper's E2 (a normal of sd 2 cm cut at
    +-3 cm, drops uniform in [5, 100] mm), outcomes drawn from the balance physics above.

    Returns
    -------
    pandas.DataFrame
        ``xOff_i, yOff_i, dropOff_i, onTop_i`` per cube and ``sample``.

    Examples
    --------
    >>> frame = towers(1000, 2, seed=0)
    >>> list(frame.columns)[:4], bool(frame["onTop_2"].le(frame["onTop_1"]).all())
    (['xOff_1', 'yOff_1', 'dropOff_1', 'xOff_2'], True)
    """
    import pandas as pd

    rng = np.random.default_rng(seed)
    cols = {}
    for i in range(1, n_cubes + 1):
        cols[f"xOff_{i}"] = np.clip(rng.normal(0, 0.02, n), -0.03, 0.03)
        cols[f"yOff_{i}"] = np.clip(rng.normal(0, 0.02, n), -0.03, 0.03)
        cols[f"dropOff_{i}"] = rng.uniform(0.005, 0.1, n)
    standing = np.ones(n, bool)
    for k in range(1, n_cubes + 1):
        der = compute(cols, derived_variables(n_cubes, range(k, k + 1)))
        limit = THRESHOLD - SLOPE * (cols[f"dropOff_{k}"] - 0.005)
        p = np.ones(n)
        for d in derived_variables(n_cubes, range(k, k + 1)):
            if d.kind == "over":
                p *= 1 / (1 + np.exp((np.abs(der[d.name]) - limit) / EDGE))
        standing &= rng.random(n) < p
        cols[f"onTop_{k}"] = standing.astype(np.int8)
    frame = pd.DataFrame(cols)
    frame["sample"] = np.arange(n)
    return frame


def physics_model(n_cubes: int, options=None):
    """The balance model of the physics :func:`towers` draws from, written down instead of
    learned: each level of each stage balances along x and along y with the logistic edge
    above (the examples' model, without data, learning or a file).

    Parameters
    ----------
    n_cubes
        The tower's height.
    options
        Its search options (:class:`search.SearchOptions`; default: the defaults).

    Returns
    -------
    search.BalanceModel

    Examples
    --------
    >>> m = physics_model(2)
    >>> [c.name for c in m.stages[1]]
    ['xBal_2_1', 'yBal_2_1', 'xBal_2_2', 'yBal_2_2']
    >>> plan = {"xOff_1": 0.0, "yOff_1": 0.0, "dropOff_1": 0.005}
    >>> round(physics_model(1).p(plan | {"xOff_1": 0.024}), 2)  # at the edge: one in two
    0.5
    """
    from bn.logistic import LogisticCause
    from search.balance.model import BalanceModel

    intercept = (THRESHOLD + SLOPE * 0.005) / EDGE
    stages = []
    for k in range(1, n_cubes + 1):
        causes = []
        for d in derived_variables(n_cubes, range(k, k + 1)):
            if d.kind == "over":
                axis, level = d.name[0], d.name.rsplit("_", 1)[1]
                parents = (f"|{d.name}|", f"dropOff_{k}")
                weights = (intercept, -1.0 / EDGE, -SLOPE / EDGE)
                causes.append(LogisticCause(f"{axis}Bal_{k}_{level}", parents, weights))
        stages.append(tuple(causes))
    return BalanceModel(n_cubes, stages, options=options)

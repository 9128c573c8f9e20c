"""Synthetic stacking data without a simulator: a noisy geometric rule per cube, and a toy
physics that simulates corrected plans: the examples of the closed loop's documentation.

A cube stays on if its centre is within 2.5 cm minus a drop-dependent margin of the settled
centre below; for towers the offsets accumulate, so an early offset can topple a later cube
(the paper's "timely shifted" effect). Once a stage fails, later outcomes are 0.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

__all__ = ["rule_towers", "stacks_and_physics"]


def rule_towers(
    n: int, n_cubes: int, rng: np.random.Generator, *, noise: float = 0.03, n_nan: int = 0
) -> pd.DataFrame:
    """``n`` towers of ``n_cubes`` whose outcomes follow the rule above, ``noise`` of them
    flipped, ``n_nan`` rows with unknown outcomes.

    Examples
    --------
    >>> frame = rule_towers(500, 1, np.random.default_rng(0))
    >>> list(frame.columns), bool(0.3 < frame["onTop_1"].mean() < 0.7)
    (['xOff_1', 'yOff_1', 'dropOff_1', 'onTop_1'], True)
    """
    cols = {}
    standing = np.ones(n, dtype=bool)
    cum_x = np.zeros(n)
    cum_y = np.zeros(n)
    for i in range(1, n_cubes + 1):
        x = rng.uniform(-0.03, 0.03, n)
        y = rng.uniform(-0.03, 0.03, n)
        z = rng.uniform(0.005, 0.1, n)
        margin = 0.02 - 0.08 * (z - 0.005)
        ok = (np.abs(x) < margin + 0.004) & (np.abs(y) < margin + 0.004)
        cum_x, cum_y = cum_x + x, cum_y + y
        # Each cube adds leverage: the tower topples when the summed offset grows too large.
        ok &= (np.abs(cum_x) < 0.03) & (np.abs(cum_y) < 0.03)
        ok ^= rng.random(n) < noise
        standing &= ok
        cols |= {f"xOff_{i}": x, f"yOff_{i}": y, f"dropOff_{i}": z}
        cols[f"onTop_{i}"] = standing.astype(np.int8)
    frame = pd.DataFrame(cols)
    for i in range(1, n_cubes + 1):
        frame[f"onTop_{i}"] = frame[f"onTop_{i}"].astype("Int8")
    if n_nan:
        rows = rng.choice(n, size=n_nan, replace=False)
        for i in range(1, n_cubes + 1):
            frame.loc[rows, f"onTop_{i}"] = pd.NA
    return frame


def stacks_and_physics(n: int = 3000, seed: int = 0):
    """Single stacks with a ``sample`` column, and a simulator of corrected plans (a cube stands
    when its centre is within 2.5 cm of the centre below): the examples of the search docs."""
    train = rule_towers(n, 1, np.random.default_rng(seed)).assign(sample=range(n))

    def physics(plans: pd.DataFrame) -> pd.DataFrame:
        ok = (plans["xOff_1"].abs() < 0.025) & (plans["yOff_1"].abs() < 0.025)
        return pd.DataFrame({"sample": plans["sample"], "onTop_1": ok.astype(int)})

    return train, physics

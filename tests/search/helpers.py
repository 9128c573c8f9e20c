"""Rigid-block towers and their physics for the closed-loop tests: a cube stays if its centre,
and the centre of mass of the cubes above each level, lies over the face below (a deterministic
rule, so every number of an evaluation can be recounted by hand)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from stackfix.variables import treatment_names

__all__ = ["HALF", "Physics", "block_rule", "towers"]

HALF = 0.025


def block_rule(plans: pd.DataFrame) -> np.ndarray:
    """(n, N) onTop of rigid blocks: level j holds if the COM of the cubes above lies on it."""
    n_cubes = sum(1 for c in plans.columns if c.startswith("xOff_"))
    out = np.zeros((len(plans), n_cubes), dtype=bool)
    ok = np.ones(len(plans), dtype=bool)
    for k in range(1, n_cubes + 1):
        for axis in ("xOff", "yOff"):
            pos = np.cumsum(
                np.stack([plans[f"{axis}_{i}"].to_numpy() for i in range(1, k + 1)], axis=1), axis=1
            )  # centre of cube i relative to cube 0
            for j in range(k):  # cubes j+1..k rest on cube j (pos 0 for the base)
                below = pos[:, j - 1] if j else 0.0
                ok &= np.abs(pos[:, j:k].mean(axis=1) - below) < HALF
        ok &= plans[f"dropOff_{k}"].to_numpy() < 0.09  # high drops fail, so dropOff matters
        out[:, k - 1] = ok
    return out


class Physics:
    """The simulator callable of the closed loop, recording what it was asked."""

    def __init__(self) -> None:
        self.calls: list[pd.DataFrame] = []

    def __call__(self, plans: pd.DataFrame) -> pd.DataFrame:
        self.calls.append(plans.copy())
        top = block_rule(plans)
        frame = pd.DataFrame(
            {
                f"onTop_{i + 1}": pd.array(top[:, i].astype(int), dtype="Int8")
                for i in range(top.shape[1])
            }
        )
        frame["sample"] = plans["sample"].to_numpy()
        return frame.iloc[::-1].reset_index(drop=True)  # any order: matched by sample


def towers(n: int, n_cubes: int, seed: int, spread: float = 0.02) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    cols = {}
    for t in treatment_names(n_cubes):
        cols[t] = (
            rng.uniform(0.005, 0.1, n)
            if t.startswith("dropOff")
            else np.clip(rng.normal(0, spread, n), -0.03, 0.03)
        )
    frame = pd.DataFrame(cols)
    frame["sample"] = rng.permutation(np.arange(1000, 1000 + n))
    top = block_rule(frame)
    for i in range(n_cubes):
        frame[f"onTop_{i + 1}"] = pd.array(top[:, i].astype(int), dtype="Int8")
    return frame

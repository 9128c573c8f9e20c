"""Why a plan would fail, for the explanation: exactly, the stage where the tower most likely
falls first and its weakest balance cause (:func:`weakest_cause`); under execution noise, the
edge of a level the robot's error most likely crosses (:func:`weakest_edge`)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from search.balance.derived import Derived
from search.balance.edges import parse_feature
from search.balance.features import features

__all__ = ["cause_probabilities", "stage_probabilities", "weakest_cause", "weakest_edge"]


def cause_probabilities(model, vals: Mapping[str, np.ndarray], stages) -> dict[str, np.ndarray]:
    """P(cause = 1 | action) of every balance cause of the given stages of ``model``."""
    from scipy.special import expit

    feats = features(vals, model.n_cubes, stages)
    return {c.name: expit(c.logit(feats)) for k in stages for c in model.stages[k - 1]}


def stage_probabilities(model, vals: Mapping[str, np.ndarray], stages) -> np.ndarray:
    """``(n, len(stages))``: P(stage k stands | stage k-1 stood, action) under ``model``."""
    from bn.logistic import and_probability

    feats = features(vals, model.n_cubes, stages)
    return np.stack([and_probability(model.stages[k - 1], feats) for k in stages], -1)


def weakest_cause(model, given: Mapping[str, float], last: int = 0) -> dict[str, Any]:
    """The stage where the tower most likely falls first and, in it, the balance cause least
    likely to hold, with its level's geometry (``{}`` when no cause has a parent)."""
    scope = range(last + 1, model.goal_stage + 1)
    vals = {k: np.array([v]) for k, v in given.items()}
    probs = cause_probabilities(model, vals, scope)
    if not probs:
        return {}
    stood = 1.0
    first: dict[int, float] = {}
    for k, s in zip(scope, stage_probabilities(model, vals, scope)[0], strict=True):
        first[k] = stood * (1.0 - float(s))
        stood *= float(s)
    stage = max(first, key=lambda k: first[k])
    mine = [c.name for c in model.stages[stage - 1] if c.name in probs and c.parents]
    if not mine:
        return {}
    name = min(mine, key=lambda c: float(probs[c][0]))
    axis, level = name[0], int(name.split("_")[2])
    feats = features(vals, model.n_cubes, range(stage, stage + 1))
    over = Derived("over", axis, stage, level)
    signed = float(feats[f"signed {over.name}"][0])
    return {
        "cause": name,
        "p": float(probs[name][0]),
        "stage": stage,
        "p_first_failure": first[stage],
        "level": level,
        "axis": axis,
        "overhang_m": signed,
        "cubes": over.cubes(),
        "below": over.below(),
        "drop_m": float(given[f"dropOff_{stage}"]),
    }


def weakest_edge(
    model, given: Mapping[str, float], last: int, noise, held: Sequence[str]
) -> dict[str, Any]:
    """The edge most likely to be crossed under the noise: the cause, its level's geometry as
    planned, the direction it tips in, the standard deviation the noise gives its overhang and
    the probability that this edge alone is crossed."""
    from scipy.special import ndtr

    from search.balance.noise_kernels import MIXTURE, clipped_drop
    from search.core.noise import DROP_FLOOR

    fa, fg, fs = model.factors
    mu = np.array([given[t] for t in model.treatments], dtype=np.float64)
    var = np.zeros(len(mu))
    for i, t in enumerate(model.treatments):
        sd = noise.sd_of(t)
        if t in held or sd == 0.0:
            continue
        if t.startswith("dropOff"):
            mu[i], var[i] = clipped_drop(mu[i], sd, DROP_FLOOR)
        else:
            var[i] = sd * sd
    best: dict[str, Any] = {}
    j = 0
    for k, causes in enumerate(model.stages, start=1):
        for c in causes:
            geometric = any(parse_feature(p) is not None for p in c.parents)
            n = 2 if geometric else 1
            if k > last and k <= model.goal_stage and geometric:
                for side in range(n):
                    m = fa[j + side] + fg[j + side] @ mu
                    s2 = float(fg[j + side] ** 2 @ var)
                    c_ = np.sqrt(s2 + MIXTURE[0] ** 2)
                    fail = float(MIXTURE[1] @ ndtr(-m / c_))
                    if not best or fail > best["p_cross"]:
                        over = next(
                            d.overhang for d in map(parse_feature, c.parents) if d is not None
                        )
                        w = np.zeros(len(mu))
                        for ww, t in zip(over.weights, over.offsets, strict=True):
                            w[model.treatments.index(t)] = ww
                        best = {
                            "cause": c.name,
                            "stage": k,
                            "level": over.level,
                            "axis": over.axis,
                            "direction": "+" if side == 0 else "-",  # the + edge fails at O >> 0
                            "overhang_m": float(w @ mu),
                            "overhang_sd_m": float(np.sqrt(w**2 @ var)),
                            "cubes": over.cubes(),
                            "below": over.below(),
                            "p_cross": fail,
                        }
            j += n
    return best

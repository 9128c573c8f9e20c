"""A balance model as the arrays its compiled kernels read (:mod:`search.balance.kernels`),
each a named tuple the kernels take whole:

* :func:`program`: a :class:`Program` (every feature a linear map of the treatment vector
  with a transform, every cause a stage, feature indices and weights) and the treatments'
  ranges;
* :func:`noise_args`: the execution noise as the kernels take it, a :class:`NoiseArgs`, with
  each cause's edges as logistic factors (:func:`search.balance.edges.edge_factors`);
* :func:`plan_arrays`: the :class:`Projections` a correction searches over, for given fixed
  variables and evidence.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from search.balance.derived import AXES, derived_variables
from search.balance.features import _abs_name, stage_features
from search.core.noise import DROP_FLOOR, Noise
from stackfix.variables import treatment_of

__all__ = [
    "NoiseArgs",
    "Program",
    "Projections",
    "noise_args",
    "plan_arrays",
    "program",
    "unboxed",
]

#: The kernels' noise argument when there is no noise (its arrays are not read).
_NO_FACTORS = (np.zeros(1), np.zeros((1, 1)), np.zeros(1, np.int64))


class Program(NamedTuple):
    """The model as its kernels read it."""

    fmap: np.ndarray  #: (features, treatments): each feature's linear map of the action
    ftype: np.ndarray  #: (features,) int: identity, absolute or signed (by its overhang)
    fref: np.ndarray  #: (features,) int: the overhang a signed landing is signed by
    cstage: np.ndarray  #: (causes,) int: each cause's stage
    cfeat: np.ndarray  #: (causes, parents) int: its parents' feature indices (-1: none)
    cw: np.ndarray  #: (causes, parents + 1): its intercept and weights


class NoiseArgs(NamedTuple):
    """The execution noise as the kernels read it (with ``noisy`` False the arrays are not
    read)."""

    noisy: bool  #: whether there is any noise
    sd: np.ndarray  #: (treatments,): each treatment's standard deviation (m)
    isdrop: np.ndarray  #: (treatments,) bool: the drops, whose executed value is clipped
    floor: float  #: the lowest executed drop (m)
    fa: np.ndarray  #: the causes' edges as logistic factors: slopes
    fg: np.ndarray  #: their offsets
    fstage: np.ndarray  #: their stages
    mix: np.ndarray  #: the logistic-as-probit mixture's weights and scales
    osd: np.ndarray  #: (treatments,): what is left unknown of a fixed one (m; 0: known exactly)


class Projections(NamedTuple):
    """What a correction searches over: per axis, the offsets it moves and the overhangs in
    scope, and the drops it may lower."""

    axis_idx: np.ndarray  #: (axes, cubes) int: each axis's offsets, cube by cube
    axis_rows: np.ndarray  #: (axes, overhangs, cubes): each overhang's weights on them
    axis_n: np.ndarray  #: (axes,) int: the overhangs of each axis in scope
    drop_idx: np.ndarray  #: (drops,) int: the drops in scope


def unboxed(value: tuple) -> tuple:
    """A named tuple of this module as the plain tuple the kernels are called with: numba
    unboxes a named tuple field by field, a plain one at once (a noise-free P of a 3-cube plan
    took 2.5 us of kernel call with the named one, 1.5 us with the plain one). The kernels read
    either by position, in the order of the named tuple's fields."""
    return tuple(value)


def program(model) -> dict[str, Any]:
    """``{"prog": Program, "lo": ..., "hi": ...}``: the model and its treatments' ranges."""
    from search.balance.kernels import ABSOLUTE, IDENTITY, SIGNED

    n = model.n_cubes
    index = {t: j for j, t in enumerate(model.treatments)}
    names = [f for k in range(1, n + 1) for f in stage_features(n, k)]
    pos = {f: i for i, f in enumerate(names)}
    fmap = np.zeros((len(names), len(model.treatments)))
    ftype = np.zeros(len(names), np.int64)
    fref = np.zeros(len(names), np.int64)
    for d in derived_variables(n):
        f = pos[_abs_name(d) if d.kind == "over" else d.name]
        for w, t in zip(d.weights, d.offsets, strict=True):
            fmap[f, index[t]] = w
        ftype[f] = ABSOLUTE if d.kind == "over" else SIGNED
        fref[f] = pos[_abs_name(d.overhang)]
    for k in range(1, n + 1):
        f = pos[f"dropOff_{k}"]
        fmap[f, index[f"dropOff_{k}"]] = 1.0
        ftype[f] = IDENTITY
    causes = [(k, c) for k, cs in enumerate(model.stages, start=1) for c in cs]
    width = max([len(c.parents) for _, c in causes] + [1])
    cstage = np.array([k for k, _ in causes], np.int64)
    cfeat = np.full((len(causes), width), -1, np.int64)
    cw = np.zeros((len(causes), width + 1))
    for i, (_, c) in enumerate(causes):
        cfeat[i, : len(c.parents)] = [pos[p] for p in c.parents]
        cw[i, : len(c.weights)] = c.weights
    lo = np.array([model.ranges[t][0] for t in model.treatments])
    hi = np.array([model.ranges[t][1] for t in model.treatments])
    return {"prog": Program(fmap, ftype, fref, cstage, cfeat, cw), "lo": lo, "hi": hi}


def noise_args(model, noise: Noise, observation: Noise | None = None) -> NoiseArgs:
    """The noise as the kernels read it: the standard deviation of each treatment, which are
    drops (clipped at ``floor``), what is left unknown of a placed cube seen through a camera
    of ``observation``'s error (:func:`search.core.noise.posterior_sd`), and the model's edge
    factors (not computed, and not read, without noise)."""
    from search.balance.noise_kernels import MIXTURE
    from search.core.noise import posterior_sd

    observation = observation or Noise()
    osd = np.array([posterior_sd(noise, observation, t) for t in model.treatments])
    noisy = not noise.is_zero or bool(osd.any())
    fa, fg, fstage = model.factors if noisy else _NO_FACTORS
    sd = np.array([noise.sd_of(t) for t in model.treatments])
    isdrop = np.array([treatment_of(t) == "dropOff" for t in model.treatments])
    return NoiseArgs(noisy, sd, isdrop, DROP_FLOOR, fa, fg, fstage, MIXTURE, osd)


def plan_arrays(model, held: Sequence[str], last: int) -> dict[str, Any]:
    """``{"free", "shape": Projections, "levels"}``: the free treatments, each axis's
    overhang rows in scope (stages after ``last`` up to the goal), the drops that may be
    lowered and the heights they may be lowered to."""
    from search.balance.kernels import DROP_LEVELS

    scope = range(last + 1, model.goal_stage + 1)
    index = {t: j for j, t in enumerate(model.treatments)}
    goal = model.goal_stage
    idx, rows, counts = [], [], []
    for axis, kind in AXES.items():
        idx.append([index[f"{kind}_{j}"] for j in range(1, goal + 1)])
        over = [
            d.weights + (0.0,) * (goal - d.stage)
            for d in derived_variables(model.n_cubes, scope)
            if d.kind == "over" and d.axis == axis
        ]
        rows.append(over)
        counts.append(len(over))
    width = max([*counts, 1])
    axis_rows = np.zeros((len(AXES), width, goal))
    for a, r in enumerate(rows):
        if r:
            axis_rows[a, : len(r)] = r
    shape = Projections(
        np.array(idx, np.int64),
        axis_rows,
        np.array(counts, np.int64),
        np.array([index[f"dropOff_{k}"] for k in scope], np.int64),
    )
    free = np.array([t not in set(held) for t in model.treatments])
    return {"free": free, "shape": shape, "levels": np.array(DROP_LEVELS)}

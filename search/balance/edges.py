"""Each balance cause's two edges as logistic factors linear in the action: the form the
noisy query integrates (:mod:`search.balance.noise_kernels`).

A cause of stage k, level l has the logit ``w_0 + w_over |O| + w_land sign(O) S + w_drop d_k``
(``O`` the signed overhang of cubes l..k over cube l-1, ``S`` the signed sum of the offsets its
landing is measured from, both linear in the action). With ``q = w_over O + w_land S`` it equals
``w_0 + w_drop d_k - |q|`` wherever the cube lands on the side the level leans to (and is larger
elsewhere, where the cause holds with P > 1 - 1e-8 for every committed model), and
``sigmoid(r - |q|) = sigmoid(r + q) sigmoid(r - q)`` up to a factor ``sigmoid(r + |q|)`` that
is 1 to the same precision: two logistic factors, one per edge of the face below (+ and -
along the axis), each linear in the action. A cause without a geometric parent is one factor.

Where the cube lands on the other side (``sign(O) q > 0``) the two factors give
``sigmoid(r - |q|)`` where the model has ``sigmoid(r + |q|)``: never more than the model,
and the same to 1e-8 wherever ``r - |q|`` stays above 20. :func:`edge_factors` refuses a model
for which that is not so over its ranges (a cause that grows more likely with its overhang, or
with a landing weight large enough to bring ``r - |q|`` below 20).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from search.balance.derived import Derived
from search.core.errors import ModelError

__all__ = ["edge_factors", "parse_feature"]


def parse_feature(name: str) -> Derived | None:
    """The derived variable a feature name stands for (``"|xOver_3_1|"``, ``"xLand_3_1"``);
    None for a drop.

    Examples
    --------
    >>> parse_feature("|yOver_3_2|").name, parse_feature("xLand_2_1").kind
    ('yOver_3_2', 'land')
    >>> parse_feature("dropOff_2") is None
    True
    """
    if name.startswith("dropOff_"):
        return None
    core = name.strip("|")
    axis, rest = core[0], core[1:]
    kind = "over" if rest.startswith("Over_") else "land"
    _, stage, level = rest.split("_")
    return Derived(kind, axis, int(stage), int(level))


def edge_factors(stages: Sequence[Sequence[Any]], treatments: Sequence[str], ranges=None):
    """The factors of every cause: ``(intercepts (J,), weights (J, treatments), stages (J,))``
    and, in ``causes`` order, two factors per geometric cause (+ edge, then - edge).

    Parameters
    ----------
    stages
        The causes of each stage (:attr:`search.BalanceModel.stages`).
    treatments
        The treatment names, in the order of the weights.
    ranges
        ``{treatment: (lo, hi)}`` (default: +-0.03 m for every offset).

    Raises
    ------
    ModelError
        For a cause whose edges are not two logistic factors to 1e-8 (see the module).

    Examples
    --------
    >>> from bn.logistic import LogisticCause
    >>> c = LogisticCause("xBal_1_1", ("|xOver_1_1|", "dropOff_1"), (60.0, -2500.0, -10.0))
    >>> a, g, s = edge_factors([(c,)], ("xOff_1", "yOff_1", "dropOff_1"))
    >>> a.tolist(), g.tolist(), s.tolist()
    ([60.0, 60.0], [[-2500.0, 0.0, -10.0], [2500.0, 0.0, -10.0]], [1, 1])
    """
    index = {t: j for j, t in enumerate(treatments)}
    fa, fg, fs = [], [], []
    for k, causes in enumerate(stages, start=1):
        for c in causes:
            q = np.zeros(len(treatments))
            h = np.zeros(len(treatments))
            geometric = False
            for w, p in zip(c.weights[1:], c.parents, strict=True):
                d = parse_feature(p)
                if d is None:
                    h[index[p]] += w
                    continue
                _check_edge(c, p, d, w, ranges)
                geometric = True
                for ww, t in zip(d.weights, d.offsets, strict=True):
                    q[index[t]] += w * ww
            sides = (h + q, h - q) if geometric else (h,)
            for g in sides:
                fa.append(float(c.weights[0]))
                fg.append(g)
                fs.append(k)
    width = len(treatments)
    return (
        np.array(fa, dtype=np.float64),
        np.array(fg, dtype=np.float64).reshape(len(fa), width),
        np.array(fs, dtype=np.int64),
    )


def _check_edge(cause, parent: str, d: Derived, w: float, ranges) -> None:
    """Refuse a parent whose weight makes the two-factor form wrong (see the module)."""
    if d.kind == "over" and w > 0:
        msg = (
            f"cause {cause.name} grows more likely with {parent} (weight {w:g}); a noisy query "
            "needs causes that weaken with the overhang"
        )
        raise ModelError(msg)
    if d.kind == "land" and w > 0:
        reach = sum(
            max(abs(x) for x in (ranges or {}).get(t, (-0.03, 0.03)))
            for ww, t in zip(d.weights, d.offsets, strict=True)
            if ww
        )
        if w * reach > cause.weights[0] - 20.0:
            msg = (
                f"cause {cause.name}: landing weight {w:g} on {parent} is too large for the "
                "noisy query (its edges would not be two logistic factors)"
            )
            raise ModelError(msg)

"""Derived variables: the geometry of a planned tower, as deterministic functions of the actions.

A tower of N cubes stands after stage k only if, at every level l <= k, the cubes l..k above
cube l-1 balance on it: their common centre of mass lies over cube l-1's top face. With cube
j placed ``xOff_j`` from the centre of cube j-1 (and the cubes resting where they are placed),
cube i sits ``xOff_l + ... + xOff_i`` from the centre of cube l-1, so the centre of mass of
cubes l..k overhangs cube l-1 by

    xOver_k_l = sum_{j=l..k} (k - j + 1) / (k - l + 1) * xOff_j

(metres, signed; the same in y). The face is a square of half-size 0.025 m, so a level tips
when ``|xOver_k_l|`` or ``|yOver_k_l|`` passes about that. Where cube k lands matters too: a
cube dropped far out on the side a level already overhangs pushes that level over, so

    xLand_k_l = sign(xOver_k_l) * sum_{j=l..k} xOff_j

is the position of cube k's centre over cube l-1, measured in the direction of the
overhang (for l = k it equals ``|xOver_k_k|`` and is left out).

These are the derived nodes of :class:`search.BalanceModel`: children of the offsets they are
computed from, parents of the stage's balance. Computing them exactly from the continuous
action, rather than from intervals of each offset, is what lets a model follow the edge of
balance, which runs diagonally through the offsets' intervals.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

__all__ = ["AXES", "Derived", "compute", "derived_variables", "ordinal"]

#: The horizontal axes and the offset kind of each.
AXES = {"x": "xOff", "y": "yOff"}

_ORDINAL = {1: "first", 2: "second", 3: "third", 4: "fourth", 5: "fifth"}


def ordinal(i: int) -> str:
    """``1 -> "first"``, ... (``"10th"`` beyond the fifth)."""
    return _ORDINAL.get(i, f"{i}th")


@dataclass(frozen=True)
class Derived:
    """One derived variable of stage ``stage`` and level ``level`` along ``axis``.

    Parameters
    ----------
    kind
        ``"over"`` (centre-of-mass overhang, signed) or ``"land"`` (landing position of cube
        ``stage`` over cube ``level - 1``, in the overhang's direction).
    axis
        ``"x"`` or ``"y"``.
    stage, level
        ``1 <= level <= stage``; ``level < stage`` for ``"land"``.

    Examples
    --------
    >>> d = Derived("over", "x", 3, 2)
    >>> d.name, d.weights
    ('xOver_3_2', (0.0, 1.0, 0.5))
    >>> d.describe()
    'the centre of mass of cubes 2-3 over cube 1 along x'
    """

    kind: str
    axis: str
    stage: int
    level: int

    def __post_init__(self) -> None:
        if self.kind not in ("over", "land") or self.axis not in AXES:
            msg = f"unknown derived variable kind {self.kind!r} / axis {self.axis!r}"
            raise ValueError(msg)
        if not 1 <= self.level <= self.stage or (self.kind == "land" and self.level == self.stage):
            msg = f"{self.kind} of stage {self.stage}, level {self.level}: no such variable"
            raise ValueError(msg)

    @property
    def name(self) -> str:
        return f"{self.axis}{'Over' if self.kind == 'over' else 'Land'}_{self.stage}_{self.level}"

    @property
    def offsets(self) -> tuple[str, ...]:
        """The offsets it is computed from: ``xOff_1 .. xOff_stage`` (those before ``level``
        with weight 0)."""
        return tuple(f"{AXES[self.axis]}_{j}" for j in range(1, self.stage + 1))

    @property
    def weights(self) -> tuple[float, ...]:
        """The linear weights over :attr:`offsets` (of the overhang, for both kinds)."""
        k, lev = self.stage, self.level
        if self.kind == "land":
            return tuple(1.0 if j >= lev else 0.0 for j in range(1, k + 1))
        return tuple((k - j + 1) / (k - lev + 1) if j >= lev else 0.0 for j in range(1, k + 1))

    @property
    def overhang(self) -> Derived:
        """The overhang whose direction a landing is measured in (itself for an overhang)."""
        return Derived("over", self.axis, self.stage, self.level)

    def cubes(self) -> str:
        """``"cubes 2-3"`` or ``"cube 3"``: the cubes above the level."""
        k, lev = self.stage, self.level
        return f"cube {k}" if lev == k else f"cubes {lev}-{k}"

    def below(self) -> str:
        """The cube the level rests on: ``"CubeDown"`` for level 1, else ``"cube l-1"``."""
        return "CubeDown" if self.level == 1 else f"cube {self.level - 1}"

    def describe(self) -> str:
        """A phrase for explanations and figures."""
        if self.kind == "over":
            return f"the centre of mass of {self.cubes()} over {self.below()} along {self.axis}"
        return (
            f"where cube {self.stage} lands over {self.below()} along {self.axis}, on the side "
            f"{Derived('over', self.axis, self.stage, self.level).cubes()} overhang"
        )


def derived_variables(n_cubes: int, stages: range | None = None) -> tuple[Derived, ...]:
    """Every derived variable of a tower of ``n_cubes``, stage by stage, level by level.

    Parameters
    ----------
    n_cubes
        Cubes of the tower.
    stages
        The stages to list (default: all of them).

    Returns
    -------
    tuple of Derived

    Examples
    --------
    >>> [d.name for d in derived_variables(2)]
    ['xOver_1_1', 'yOver_1_1', 'xOver_2_1', 'yOver_2_1', 'xLand_2_1', 'yLand_2_1', \
'xOver_2_2', 'yOver_2_2']
    """
    out = []
    for k in stages if stages is not None else range(1, n_cubes + 1):
        for lev in range(1, k + 1):
            out += [Derived("over", a, k, lev) for a in AXES]
            if lev < k:
                out += [Derived("land", a, k, lev) for a in AXES]
    return tuple(out)


def compute(values: Mapping[str, object], variables) -> dict[str, np.ndarray]:
    """The derived variables' values (metres) from the offsets (metres, arrays or numbers).

    Parameters
    ----------
    values
        Offset name -> value(s): every ``xOff_j``/``yOff_j`` the variables are computed from.
    variables
        The :class:`Derived` variables to compute.

    Returns
    -------
    dict
        Name -> values (arrays of the offsets' shape).

    Examples
    --------
    >>> v = {"xOff_1": 0.02, "xOff_2": 0.01, "yOff_1": 0.0, "yOff_2": -0.01}
    >>> out = compute(v, derived_variables(2, range(2, 3)))
    >>> round(float(out["xOver_2_1"]), 4), round(float(out["xLand_2_1"]), 4)
    (0.025, 0.03)
    >>> round(float(out["yLand_2_1"]), 4)
    0.01
    """
    arrays = {}
    out: dict[str, np.ndarray] = {}
    for d in variables:
        for name in d.offsets:
            if name not in arrays:
                arrays[name] = np.asarray(values[name], dtype=np.float64)
        lin = sum(w * arrays[n] for w, n in zip(d.weights, d.offsets, strict=True) if w)
        if d.kind == "over":
            out[d.name] = np.asarray(lin, dtype=np.float64)
        else:
            over = d.overhang
            o = out.get(over.name)
            if o is None:
                ow = zip(over.weights, over.offsets, strict=True)
                o = np.asarray(sum(w * arrays[n] for w, n in ow if w), dtype=np.float64)
            out[d.name] = np.where(o < 0, -1.0, 1.0) * lin
    return out

"""Sampling distributions of the stacking parameters, counter-based so that sample ``i`` of a
seed is the same whatever the batch size, part size or number of workers.

Every draw is a pure function of ``(seed, sample index, stream)``: the three are hashed with
SplitMix64 into a uniform number in (0, 1), which is then mapped through the inverse CDF of the
target distribution.  Streams are numbered ``3 * (cube - 1) + k`` for ``k = 0, 1, 2`` =
``xOff, yOff, dropOff``. The experiments that use these distributions are in
:mod:`mjxstack.experiments`.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np
from scipy import special

from mjxstack.errors import ConfigError
from stackfix.variables import CUBE_TREATMENTS

#: Physically meaningful range of each parameter (m): beyond a cube width sideways the cube
#: misses the tower entirely; drops are limited to 0.25 m.
BOUNDS = {"xOff": (-0.05, 0.05), "yOff": (-0.05, 0.05), "dropOff": (0.0, 0.25)}

_M64 = np.uint64(0xFFFFFFFFFFFFFFFF)


def _splitmix(x: np.ndarray) -> np.ndarray:
    x = (x + np.uint64(0x9E3779B97F4A7C15)) & _M64
    x = ((x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)) & _M64
    x = ((x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)) & _M64
    return x ^ (x >> np.uint64(31))


def uniform01(seed: int, index: np.ndarray, stream: int) -> np.ndarray:
    """Uniform numbers in the open interval (0, 1), one per sample index."""
    with np.errstate(over="ignore"):
        h = _splitmix(np.full(1, seed & 0xFFFFFFFFFFFFFFFF, dtype=np.uint64))
        h = _splitmix(h ^ np.asarray(index, dtype=np.uint64))
        h = _splitmix(h ^ np.uint64(stream))
    return ((h >> np.uint64(11)).astype(np.float64) + 0.5) * 2.0**-53


@dataclass(frozen=True)
class Uniform:
    """``U[lo, hi]``."""

    lo: float
    hi: float

    def __post_init__(self) -> None:
        _check_bounds(self.lo, self.hi, f"uniform({self.lo}, {self.hi})")

    def ppf(self, u: np.ndarray) -> np.ndarray:
        return self.lo + u * (self.hi - self.lo)

    def describe(self) -> str:
        return f"uniform({self.lo:g}, {self.hi:g})"


@dataclass(frozen=True)
class TruncNormal:
    """``N(mean, sd)`` truncated to ``[lo, hi]`` (sampled by inverse CDF)."""

    mean: float
    sd: float
    lo: float
    hi: float

    def __post_init__(self) -> None:
        text = f"normal({self.mean}, {self.sd}, {self.lo}, {self.hi})"
        _check_bounds(self.lo, self.hi, text)
        if not (math.isfinite(self.sd) and self.sd > 0):
            msg = f"distribution {text}: expected sd > 0"
            raise ConfigError(msg)
        if not math.isfinite(self.mean):
            msg = f"distribution {text}: expected a finite mean"
            raise ConfigError(msg)
        if self._mass() <= 1e-12:
            msg = f"distribution {text}: [lo, hi] holds no probability mass"
            raise ConfigError(msg)

    def _mass(self) -> float:
        a, b = (
            special.ndtr((self.lo - self.mean) / self.sd),
            special.ndtr((self.hi - self.mean) / self.sd),
        )
        return float(b - a)

    def ppf(self, u: np.ndarray) -> np.ndarray:
        a = special.ndtr((self.lo - self.mean) / self.sd)
        b = special.ndtr((self.hi - self.mean) / self.sd)
        x = self.mean + self.sd * special.ndtri(a + u * (b - a))
        return np.clip(x, self.lo, self.hi)

    def describe(self) -> str:
        return f"normal({self.mean:g}, {self.sd:g}, {self.lo:g}, {self.hi:g})"


Distribution = Uniform | TruncNormal


def _check_bounds(lo: float, hi: float, text: str) -> None:
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        msg = f"distribution {text}: expected finite bounds with lo < hi"
        raise ConfigError(msg)


_DIST_RE = re.compile(r"^\s*(\w+)\s*=\s*(uniform|normal)\s*\(([^)]*)\)\s*$")


def parse_dist(text: str) -> tuple[str, Distribution]:
    """Parse ``NAME=uniform(lo,hi)`` or ``NAME=normal(mean,sd[,lo,hi])``.

    ``NAME`` is ``xOff``, ``yOff``, ``dropOff`` (every cube) or e.g. ``xOff_2`` (one cube).

    Parameters
    ----------
    text : str
        The distribution, numbers in metres. ``normal`` without bounds is truncated to the
        parameter's valid range (:data:`BOUNDS`: ``[-0.05, 0.05]`` for ``xOff`` and ``yOff``,
        ``[0, 0.25]`` for ``dropOff``); given bounds must lie within it.

    Returns
    -------
    (name, dist) : tuple of str and Uniform or TruncNormal
        The variable it applies to and its distribution.

    Raises
    ------
    ConfigError
        For malformed text, an unknown variable, non-finite or wrongly many numbers, empty or
        reversed bounds, or a range that leaves :data:`BOUNDS`.

    Examples
    --------
    >>> parse_dist("xOff=normal(0, 0.01)")
    ('xOff', TruncNormal(mean=0.0, sd=0.01, lo=-0.05, hi=0.05))
    >>> name, dist = parse_dist("dropOff_2 = uniform(0.005, 0.05)")
    >>> name, dist, dist.describe()
    ('dropOff_2', Uniform(lo=0.005, hi=0.05), 'uniform(0.005, 0.05)')
    >>> parse_dist("dropOff=uniform(0, 0.5)")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    mjxstack.errors.ConfigError: ...: range [0.0, 0.5] leaves the valid range [0.0, 0.25] m
    """
    m = _DIST_RE.match(text)
    if not m:
        msg = (
            f"distribution {text!r}: expected NAME=uniform(lo,hi) or "
            f"NAME=normal(mean,sd[,lo,hi]) with NAME one of {list(CUBE_TREATMENTS)} or e.g. xOff_2"
        )
        raise ConfigError(msg)
    name, kind, args = m.groups()
    base = name.split("_")[0]
    if base not in CUBE_TREATMENTS or (
        name != base and not re.fullmatch(rf"{base}_[1-9]\d*", name)
    ):
        msg = (
            f"distribution {text!r}: unknown variable {name!r}; known: {list(CUBE_TREATMENTS)} "
            "(optionally _i)"
        )
        raise ConfigError(msg)
    try:
        values = [float(a) for a in args.split(",")]
    except ValueError:
        msg = f"distribution {text!r}: arguments must be numbers"
        raise ConfigError(msg) from None
    bad = [a.strip() for a, v in zip(args.split(","), values, strict=True) if not math.isfinite(v)]
    if bad:
        msg = f"distribution {text!r}: argument {bad[0]!r} is not a finite number"
        raise ConfigError(msg)
    lo_b, hi_b = BOUNDS[base]
    if kind == "uniform":
        if len(values) != 2:
            msg = f"distribution {text!r}: uniform takes 2 arguments (lo, hi)"
            raise ConfigError(msg)
        dist: Distribution = Uniform(*values)
        lo, hi = values
    else:
        if len(values) not in (2, 4):
            msg = f"distribution {text!r}: normal takes 2 or 4 arguments (mean, sd[, lo, hi])"
            raise ConfigError(msg)
        lo, hi = (values[2], values[3]) if len(values) == 4 else (lo_b, hi_b)
        dist = TruncNormal(values[0], values[1], lo, hi)
    if lo < lo_b or hi > hi_b:
        msg = f"distribution {text!r}: range [{lo}, {hi}] leaves the valid range [{lo_b}, {hi_b}] m"
        raise ConfigError(msg)
    return name, dist

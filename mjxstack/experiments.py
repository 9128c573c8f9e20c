"""The experiments of the paper, in one registry: what is sampled, and how it is discretized.

An :class:`Experiment` names a tower height, one sampling distribution per parameter and cube
(docs/design.md, "Sampling distributions") and the paper's interval count per treatment variable
(its Tables 1 and 5), so that simulation (``mjxstack.rollout``) and learning
(``stackfix learn``) read the same definition:

* ``e1``: one cube; ``xOff, yOff ~ U[-0.03, 0.03]``, ``dropOff ~ U[0.005, 0.1]`` (m); 5 x/y
  intervals, 3 for ``dropOff``.
* ``e2``: three cubes; ``xOff, yOff ~ N(0, 0.02)`` truncated to [-0.03, 0.03],
  ``dropOff ~ N(0.01, 0.03)`` truncated to [0.005, 0.1]; 5 x/y intervals for cubes 1-2,
  3 from cube 3 on, 3 for every ``dropOff``.

Another tower height (``--cubes``) keeps the experiment's distributions and interval rule.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from mjxstack.errors import ConfigError
from mjxstack.sampling import Distribution, TruncNormal, Uniform, parse_dist, uniform01
from stackfix.limits import MAX_CUBES
from stackfix.variables import CUBE_TREATMENTS, SUPPORT, outcome_names, treatment_names

__all__ = ["EXPERIMENTS", "MAX_CUBES", "Experiment", "experiment"]


@dataclass(frozen=True)
class Experiment:
    """A tower height, a distribution per parameter (and cube), an interval count per variable.

    ``dists`` maps a kind (``"xOff"``) or one cube's variable (``"xOff_2"``, which wins) to its
    distribution; ``intervals`` maps every treatment variable to its number of intervals.
    """

    name: str
    n_cubes: int
    dists: dict[str, Distribution] = field(hash=False)
    intervals: dict[str, int] = field(hash=False, default_factory=dict)

    @property
    def treatments(self) -> tuple[str, ...]:
        """``xOff_1, yOff_1, dropOff_1, xOff_2, ...``: the variables the robot sets."""
        return treatment_names(self.n_cubes)

    @property
    def outcomes(self) -> tuple[str, ...]:
        """``onTop_1 .. onTop_N``."""
        return outcome_names(self.n_cubes)

    def dist(self, kind: str, cube: int) -> Distribution:
        return self.dists.get(f"{kind}_{cube}", self.dists[kind])

    def describe(self) -> dict[str, str]:
        return {
            f"{k}_{i}": self.dist(k, i).describe()
            for i in range(1, self.n_cubes + 1)
            for k in CUBE_TREATMENTS
        }

    def sample(self, seed: int, start: int, stop: int) -> np.ndarray:
        """(stop - start, n_cubes, 3) parameters of samples ``start..stop-1`` (m)."""
        index = np.arange(start, stop, dtype=np.uint64)
        out = np.empty((stop - start, self.n_cubes, 3))
        for i in range(1, self.n_cubes + 1):
            for k, kind in enumerate(CUBE_TREATMENTS):
                out[:, i - 1, k] = self.dist(kind, i).ppf(uniform01(seed, index, 3 * (i - 1) + k))
        return out


def _e1() -> dict[str, Distribution]:
    return {
        "xOff": Uniform(*SUPPORT["xOff"]),
        "yOff": Uniform(*SUPPORT["yOff"]),
        "dropOff": Uniform(*SUPPORT["dropOff"]),
    }


def _e2() -> dict[str, Distribution]:
    return {
        "xOff": TruncNormal(0.0, 0.02, *SUPPORT["xOff"]),
        "yOff": TruncNormal(0.0, 0.02, *SUPPORT["yOff"]),
        "dropOff": TruncNormal(0.01, 0.03, *SUPPORT["dropOff"]),
    }


def _e1_intervals(cube: int, kind: str) -> int:
    return 3 if kind == "dropOff" else 5


def _e2_intervals(cube: int, kind: str) -> int:
    if kind == "dropOff":
        return 3
    return 5 if cube <= 2 else 3  # the third cube's x/y: 3 intervals (paper Table 5)


#: name -> (default number of cubes, distributions, interval count of (cube, kind))
EXPERIMENTS: dict[
    str, tuple[int, Callable[[], dict[str, Distribution]], Callable[[int, str], int]]
] = {
    "e1": (1, _e1, _e1_intervals),
    "e2": (3, _e2, _e2_intervals),
}


def experiment(name: str, n_cubes: int | None = None, dists: list[str] | None = None) -> Experiment:
    """The named experiment, optionally with another tower height and user distributions.

    Parameters
    ----------
    name : str
        A key of :data:`EXPERIMENTS`: ``"e1"`` (one cube, uniform offsets) or ``"e2"`` (three
        cubes, truncated normal offsets).
    n_cubes : int, optional
        Upper cubes per tower, 1 to :data:`MAX_CUBES`; default: the experiment's own (1 for
        ``e1``, 3 for ``e2``). The experiment's distributions and interval rule carry over.
    dists : list of str, optional
        Distributions replacing the experiment's, each as :func:`mjxstack.parse_dist` reads
        it (``"xOff=uniform(-0.01,0.01)"`` for every cube, ``"dropOff_2=..."`` for one; the
        one-cube form wins). Offsets in metres.

    Returns
    -------
    Experiment
        Its ``treatments`` (``xOff_1, yOff_1, dropOff_1, ...``), ``outcomes`` (``onTop_i``),
        ``intervals`` per treatment variable, and :meth:`Experiment.sample`, which draws an
        (n, n_cubes, 3) array of offsets (m) that depends only on the seed and sample indices.

    Raises
    ------
    ConfigError
        For an unknown name, a tower height outside [1, :data:`MAX_CUBES`], a malformed
        distribution or one for a cube above ``n_cubes``.

    Examples
    --------
    >>> exp = experiment("e2", n_cubes=4, dists=["dropOff_4=uniform(0.005, 0.02)"])
    >>> exp.n_cubes, exp.outcomes
    (4, ('onTop_1', 'onTop_2', 'onTop_3', 'onTop_4'))
    >>> exp.intervals["xOff_1"], exp.intervals["xOff_3"], exp.intervals["dropOff_4"]
    (5, 3, 3)
    >>> exp.describe()["dropOff_4"], exp.describe()["dropOff_1"]
    ('uniform(0.005, 0.02)', 'normal(0.01, 0.03, 0.005, 0.1)')
    >>> params = exp.sample(seed=0, start=0, stop=5)
    >>> params.shape
    (5, 4, 3)
    >>> bool((params[1:3] == exp.sample(seed=0, start=1, stop=3)).all())
    True
    >>> experiment("e1", n_cubes=11)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    mjxstack.errors.ConfigError: cubes=11: expected an integer in [1, 10] (taller towers ...
    """
    if name not in EXPERIMENTS:
        msg = f"unknown experiment {name!r}; known: {sorted(EXPERIMENTS)}"
        raise ConfigError(msg)
    default_n, factory, counts = EXPERIMENTS[name]
    n = default_n if n_cubes is None else n_cubes
    if not isinstance(n, int) or not 1 <= n <= MAX_CUBES:
        msg = (
            f"cubes={n_cubes!r}: expected an integer in [1, {MAX_CUBES}] (taller towers of "
            "centred cubes lean and fall in this physics)"
        )
        raise ConfigError(msg)
    table = factory()
    for text in dists or []:
        key, dist = parse_dist(text)
        if "_" in key and int(key.split("_")[1]) > n:
            msg = f"distribution {text!r}: cube {key.split('_')[1]} > cubes={n}"
            raise ConfigError(msg)
        table[key] = dist
    intervals = {f"{k}_{i}": counts(i, k) for i in range(1, n + 1) for k in CUBE_TREATMENTS}
    return Experiment(name, n, table, intervals)

"""Discretization of continuous variables: bnlearn's quantile and interval methods, and a
supervised one.

* ``"quantile"`` (the default, as bnlearn's ``discretize(method="quantile")``): the breaks of a
  variable cut into k intervals are its type-7 sample quantiles at probabilities
  ``0, 1/k, ..., 1`` (computed as R does: ``(1 - h) x[lo] + h x[hi]``).
* ``"interval"`` (bnlearn's ``method="interval"``): k intervals of equal width between the
  smallest and the largest value.
* ``"supervised"``: the k intervals whose labels tell the most about a discrete ``target``
  (e.g. the stage at which a tower fell): the inner breaks are chosen among ``candidates``
  quantile points so as to minimise the conditional entropy of the target given the interval
  (equivalently, maximise their mutual information), exactly, by dynamic programming over the
  candidate points (O(k m^2) for m candidates). The outer breaks are the smallest and largest
  values, as for the other methods.

Intervals are ``[c0, c1], (c1, c2], ..., (c_{k-1}, c_k]``; at transform time values below
c0 fall in the first interval and values above c_k in the last. Heavy ties that make two
breaks equal would give a zero-length interval: that is an error, as in bnlearn.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from bn.data import DiscreteData
from bn.errors import DataError, DiscretizationError

__all__ = [
    "MAX_CANDIDATES",
    "METHODS",
    "Discretizer",
    "discretize",
    "interval_breaks",
    "quantile_breaks",
    "supervised_breaks",
]

METHODS = ("quantile", "interval", "supervised")

_FORMAT = "bn.Discretizer"
_VERSION = 1

#: The most candidate breaks of the supervised method: its search holds a cost for every pair
#: of candidates (2,000 candidates: about 100 MB for a two-class target).
MAX_CANDIDATES = 2000


def _check_candidates(candidates) -> None:
    if (
        isinstance(candidates, bool)
        or not isinstance(candidates, int | np.integer)
        or not 2 <= candidates <= MAX_CANDIDATES
    ):
        msg = (
            f"candidates must be an integer in [2, {MAX_CANDIDATES}] (the search holds a cost "
            f"for every pair of them), got {candidates!r}"
        )
        raise DiscretizationError(msg)


def quantile_breaks(values: np.ndarray, k: int) -> np.ndarray:
    """Type-7 quantiles at ``0, 1/k, ..., 1``: the breaks of ``k`` quantile intervals.

    Parameters
    ----------
    values
        The continuous values.
    k
        The number of intervals.

    Returns
    -------
    numpy.ndarray
        ``(k + 1,)`` breaks.

    Examples
    --------
    >>> import numpy as np
    >>> quantile_breaks(np.arange(11.0), 2)
    array([ 0.,  5., 10.])
    """
    x = np.sort(np.asarray(values, dtype=np.float64))
    n = x.size
    # R's seq(0, 1, length.out = k + 1) is i * (1 / k) with the last value exactly 1.
    probs = np.arange(k + 1) * (1.0 / k)
    probs[-1] = 1.0
    index = (n - 1) * probs
    lo = np.floor(index).astype(np.intp)
    hi = np.ceil(index).astype(np.intp)
    h = index - lo
    q = x[lo].copy()
    inner = (index > lo) & (x[hi] != q)
    q[inner] = (1 - h[inner]) * q[inner] + h[inner] * x[hi[inner]]
    return q


def interval_breaks(values: np.ndarray, k: int) -> np.ndarray:
    """``k`` intervals of equal width from the smallest to the largest value.

    Parameters
    ----------
    values, k
        As :func:`quantile_breaks`.

    Returns
    -------
    numpy.ndarray
        The ``k + 1`` breaks, equally spaced.

    Examples
    --------
    >>> import numpy as np
    >>> interval_breaks(np.array([0.0, 1.0, 4.0]), 2)
    array([0., 2., 4.])
    """
    x = np.asarray(values, dtype=np.float64)
    lo, hi = float(x.min()), float(x.max())
    out = lo + (hi - lo) * (np.arange(k + 1) / k)
    out[0], out[-1] = lo, hi
    return out


def _entropy_cost(counts: np.ndarray) -> np.ndarray:
    """``N H(target | interval)`` of intervals from their class counts (..., classes)."""
    n = counts.sum(axis=-1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = np.where(counts > 0, counts * np.log(np.where(n > 0, counts / n, 1.0)), 0.0)
    return -terms.sum(axis=-1)


def supervised_breaks(
    values: np.ndarray, target: np.ndarray, k: int, candidates: int = 100
) -> np.ndarray:
    """Breaks of the ``k`` intervals that minimise the entropy of ``target`` given the interval.

    The inner breaks are chosen among the ``candidates`` (type-7 quantile points at ``1/m, ...,
    (m-1)/m``, ties merged) by dynamic programming; among optimal choices the one with the
    leftmost breaks wins.

    Parameters
    ----------
    values
        The continuous values.
    target
        One discrete label (any hashable values) per value.
    k
        The number of intervals.
    candidates
        The number of candidate quantile points.

    Returns
    -------
    numpy.ndarray
        ``(k + 1,)`` breaks.

    Raises
    ------
    DiscretizationError
        When fewer than ``k - 1`` distinct candidate points exist.

    Examples
    --------
    >>> import numpy as np
    >>> x = np.linspace(-1, 1, 201)
    >>> supervised_breaks(x, (abs(x) < 0.5).astype(int), 3, candidates=40)
    array([-1. , -0.5,  0.5,  1. ])
    """
    x = np.asarray(values, dtype=np.float64)
    _, y = np.unique(np.asarray(target), return_inverse=True)
    if y.size != x.size:
        msg = f"target has {y.size} labels for {x.size} values"
        raise DiscretizationError(msg)
    lo, hi = float(x.min()), float(x.max())
    _check_candidates(candidates)
    cand = np.unique(quantile_breaks(x, candidates)[1:-1])
    cand = cand[(cand > lo) & (cand < hi)]
    m = cand.size + 1  # micro-intervals between consecutive candidate points
    if m < k:
        msg = (
            f"only {cand.size} distinct candidate breaks for {k} intervals; use fewer "
            "intervals or more candidates"
        )
        raise DiscretizationError(msg)
    micro = np.searchsorted(cand, x, side="left")  # right-closed, as the intervals
    n_classes = int(y.max()) + 1
    counts = np.bincount(micro * n_classes + y, minlength=m * n_classes).reshape(m, n_classes)
    cum = np.vstack([np.zeros(n_classes), np.cumsum(counts, axis=0)])  # (m + 1, classes)
    # cost[i, j]: one interval over micro-intervals i .. j-1 (i < j)
    cost = _entropy_cost(cum[None, :, :] - cum[:, None, :])
    cost[np.tril_indices(m + 1)] = np.inf
    best = cost[0].copy()  # best[j]: 1 interval over micro 0 .. j-1
    back = []
    for _ in range(k - 1):
        total = best[:, None] + cost  # previous end i, new interval i .. j-1
        arg = np.argmin(total, axis=0)  # the first (leftmost) minimum
        best = total[arg, np.arange(m + 1)]
        back.append(arg)
    ends = [m]
    for arg in reversed(back):
        ends.append(int(arg[ends[-1]]))
    inner = sorted(ends[1:])
    return np.array([lo, *(cand[i - 1] for i in inner), hi], dtype=np.float64)


def _format_labels(edges: np.ndarray) -> tuple[str, ...]:
    # As R's cut(): 3 significant digits, more when needed to tell breaks apart.
    for digits in range(3, 18):
        txt = [f"{v:.{digits}g}" for v in edges]
        if len(set(txt)) == len(txt):
            break
    first = f"[{txt[0]},{txt[1]}]"
    return (first, *(f"({a},{b}]" for a, b in zip(txt[1:-1], txt[2:], strict=True)))


class Discretizer:
    """Remembers quantile breaks per variable and applies them to new data.

    ``edges(var)`` is the break array ``c0 < c1 < ... < ck``; interval ``j`` is
    ``(c_j, c_{j+1}]`` (the first one closed on the left too).
    """

    def __init__(
        self,
        edges: Mapping[str, Sequence[float]],
        labels: Mapping[str, Sequence[str]] | None = None,
        method: str | Mapping[str, str] = "quantile",
    ) -> None:
        per = dict(method) if isinstance(method, Mapping) else dict.fromkeys(edges, method)
        bad = sorted({str(v) for v in per.values()} - set(METHODS))
        if bad or set(per) != set(edges):
            msg = f"method must be one of {list(METHODS)} for every variable, got {per!r}"
            raise DiscretizationError(msg)
        self._method = {str(k): str(v) for k, v in per.items()}
        self._edges: dict[str, np.ndarray] = {}
        self._labels: dict[str, tuple[str, ...]] = {}
        for name, e in edges.items():
            arr = np.array(e, dtype=np.float64)
            if arr.ndim != 1 or arr.size < 3:
                msg = f"variable {name!r}: need at least 3 breaks (2 intervals), got {arr.tolist()}"
                raise DiscretizationError(msg)
            if not np.all(np.isfinite(arr)):
                msg = f"variable {name!r}: breaks must be finite, got {arr.tolist()}"
                raise DiscretizationError(msg)
            same = np.flatnonzero(np.diff(arr) <= 0)
            if same.size:
                j = int(same[0])
                msg = (
                    f"variable {name!r}: breaks {arr[j]!r} and {arr[j + 1]!r} (intervals {j} and "
                    f"{j + 1}) "
                    "give a zero-length or reversed interval; the values have too many ties for "
                    f"{arr.size - 1} quantile intervals, use fewer"
                )
                raise DiscretizationError(msg)
            arr.flags.writeable = False
            self._edges[str(name)] = arr
            lab = tuple(labels[name]) if labels and name in labels else _format_labels(arr)
            if len(lab) != arr.size - 1 or len(set(lab)) != len(lab):
                msg = f"variable {name!r}: need {arr.size - 1} distinct labels, got {list(lab)}"
                raise DiscretizationError(msg)
            self._labels[str(name)] = lab

    # ---------------------------------------------------------------- queries
    @property
    def variables(self) -> tuple[str, ...]:
        return tuple(self._edges)

    def _check(self, var: str) -> str:
        if var not in self._edges:
            msg = f"unknown variable {var!r}; the discretizer knows {list(self._edges)}"
            raise DiscretizationError(msg)
        return var

    def edges(self, var: str) -> np.ndarray:
        """Break array ``(n_intervals + 1,)``, read-only."""
        return self._edges[self._check(var)]

    def n_intervals(self, var: str) -> int:
        return self._edges[self._check(var)].size - 1

    def labels(self, var: str) -> tuple[str, ...]:
        return self._labels[self._check(var)]

    def method(self, var: str) -> str:
        """How the breaks of ``var`` were learned (``"quantile"``, ``"interval"``, ...)."""
        return self._method[self._check(var)]

    def label(self, var: str, k: int) -> str:
        return self.labels(var)[self._interval(var, k)]

    def midpoint(self, var: str, k: int) -> float:
        e = self.edges(var)
        k = self._interval(var, k)
        return float((e[k] + e[k + 1]) / 2)

    def bounds(self, var: str, k: int) -> tuple[float, float]:
        e = self.edges(var)
        k = self._interval(var, k)
        return float(e[k]), float(e[k + 1])

    def _interval(self, var: str, k: int) -> int:
        n = self.n_intervals(var)
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or not 0 <= k < n:
            msg = f"variable {var!r}: interval {k!r} out of range 0 .. {n - 1}"
            raise DiscretizationError(msg)
        return int(k)

    def interval_index(self, var: str, values) -> np.ndarray:
        """Interval of each value (vectorized); out-of-range values go to the end intervals."""
        e = self.edges(var)
        v = np.asarray(values, dtype=np.float64)
        if np.isnan(v).any():
            msg = f"variable {var!r}: {int(np.isnan(v).sum())} NaN value(s) cannot be discretized"
            raise DiscretizationError(msg)
        return np.searchsorted(e[1:-1], v, side="left").astype(np.intp)

    def transform(self, frame, levels: Mapping[str, Sequence[str]] | None = None) -> DiscreteData:
        """Discretize the known variables of ``frame`` (DataFrame or mapping of 1-D arrays).

        Other columns are passed through as discrete columns (see
        :meth:`DiscreteData.from_frame`; ``levels`` declares theirs). Column order is kept.
        """
        import pandas as pd

        df = frame if isinstance(frame, pd.DataFrame) else pd.DataFrame(dict(frame))
        missing = [v for v in self._edges if v not in df.columns]
        if missing:
            msg = (
                f"columns {missing} to discretize are not in the data (columns: {list(df.columns)})"
            )
            raise DiscretizationError(msg)
        cols: dict[str, Any] = {}
        for name in df.columns:
            if name in self._edges:
                idx = self.interval_index(name, df[name].to_numpy())
                cols[name] = pd.Categorical.from_codes(idx, categories=list(self._labels[name]))
            else:
                cols[name] = df[name]
        return DiscreteData.from_frame(pd.DataFrame(cols, index=df.index), levels)

    # ---------------------------------------------------------- persistence
    def to_dict(self) -> dict[str, Any]:
        return {
            "format": _FORMAT,
            "schema_version": _VERSION,
            "method": "quantile" if set(self._method.values()) == {"quantile"} else "mixed",
            "variables": {
                v: {
                    "edges": self._edges[v].tolist(),
                    "labels": list(self._labels[v]),
                    "method": self._method[v],
                }
                for v in self._edges
            },
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Discretizer:
        if not isinstance(d, Mapping) or d.get("format") != _FORMAT:
            got = d.get("format") if isinstance(d, Mapping) else type(d).__name__
            msg = f"not a discretizer description (format {got!r}, expected {_FORMAT!r})"
            raise DiscretizationError(msg)
        if d.get("schema_version") != _VERSION:
            msg = (
                f"unsupported discretizer schema_version {d.get('schema_version')!r}; expected "
                f"{_VERSION}"
            )
            raise DiscretizationError(msg)
        try:
            vs = d["variables"]
            return cls(
                {k: v["edges"] for k, v in vs.items()},
                {k: v["labels"] for k, v in vs.items()},
                {k: v.get("method", "quantile") for k, v in vs.items()},
            )
        except (KeyError, TypeError, AttributeError, ValueError) as exc:
            msg = f"malformed discretizer description: missing or bad field ({exc})"
            raise DiscretizationError(msg) from None

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=1)

    @classmethod
    def from_json(cls, text: str) -> Discretizer:
        try:
            return cls.from_dict(json.loads(text))
        except json.JSONDecodeError as exc:
            msg = f"discretizer JSON is not valid JSON: {exc}"
            raise DiscretizationError(msg) from exc

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Discretizer):
            return NotImplemented
        return (
            self.variables == other.variables
            and all(np.array_equal(self._edges[v], other._edges[v]) for v in self._edges)
            and self._labels == other._labels
            and self._method == other._method
        )

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        inner = ", ".join(f"{v}: {self.n_intervals(v)}" for v in self._edges)
        return f"Discretizer({inner})"


def discretize(
    values,
    breaks: int | Mapping[str, int],
    method: str | Mapping[str, str] = "quantile",
    *,
    target=None,
    candidates: int = 100,
) -> Discretizer:
    """Learn breaks from training data.

    Parameters
    ----------
    values
        A DataFrame or mapping ``name -> 1-D array`` of continuous values (no NaN).
    breaks
        Number of intervals, for all variables or per variable (``{name: k}``; every
        variable of ``values`` must be listed).
    method
        ``"quantile"`` (bnlearn's default), ``"interval"`` or ``"supervised"``, for all
        variables or per variable.
    target, candidates
        For ``"supervised"``: one discrete label per row, and the number of candidate
        quantile points the breaks are chosen among.

    Returns
    -------
    Discretizer
        The breaks and interval labels of every variable.

    Examples
    --------
    >>> import numpy as np
    >>> disc = discretize({"x": np.linspace(-1, 1, 201)}, 2)
    >>> disc.edges("x"), disc.labels("x")
    (array([-1.,  0.,  1.]), ('[-1,0]', '(0,1]'))
    """
    import pandas as pd

    cols = (
        {str(c): values[c] for c in values.columns}
        if isinstance(values, pd.DataFrame)
        else dict(values)
    )
    if not cols:
        msg = "no variables to discretize"
        raise DataError(msg)
    if isinstance(breaks, Mapping):
        missing = [v for v in cols if v not in breaks]
        extra = [v for v in breaks if v not in cols]
        if missing or extra:
            msg = f"breaks must list exactly the variables: missing {missing}, unknown {extra}"
            raise DiscretizationError(msg)
        per = dict(breaks)
    else:
        per = dict.fromkeys(cols, breaks)
    how = dict(method) if isinstance(method, Mapping) else dict.fromkeys(cols, method)
    if set(how) != set(cols) or not set(how.values()) <= set(METHODS):
        msg = f"method must be one of {list(METHODS)} for every variable, got {method!r}"
        raise DiscretizationError(msg)
    if "supervised" in how.values():
        if target is None:
            msg = "the supervised method needs a target (one discrete label per row)"
            raise DiscretizationError(msg)
        _check_candidates(candidates)
    edges = {}
    for name, v in cols.items():
        k = per[name]
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 2:
            msg = f"variable {name!r}: number of intervals must be an integer >= 2, got {k!r}"
            raise DiscretizationError(msg)
        try:
            arr = np.asarray(v, dtype=np.float64)
        except (TypeError, ValueError, OverflowError):
            msg = f"variable {name!r}: holds values that are not numbers; discretize numbers only"
            raise DiscretizationError(msg) from None
        if arr.ndim != 1 or arr.size == 0:
            msg = f"variable {name!r}: expected a non-empty 1-D array, got shape {arr.shape}"
            raise DiscretizationError(msg)
        if np.isnan(arr).any():
            msg = f"variable {name!r}: {int(np.isnan(arr).sum())} NaN value(s); remove them first"
            raise DiscretizationError(msg)
        if how[name] == "quantile":
            edges[name] = quantile_breaks(arr, int(k))
        elif how[name] == "interval":
            edges[name] = interval_breaks(arr, int(k))
        else:
            edges[name] = supervised_breaks(arr, target, int(k), candidates)
    return Discretizer(edges, method=how)

"""Quantile discretization of continuous variables, as bnlearn's ``discretize(method="quantile")``.

The breaks of a variable cut into k intervals are its type-7 sample quantiles at
probabilities ``0, 1/k, ..., 1`` (computed as R does: ``(1 - h) x[lo] + h x[hi]``).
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

__all__ = ["Discretizer", "discretize", "quantile_breaks"]

_FORMAT = "bn.Discretizer"
_VERSION = 1


def quantile_breaks(values: np.ndarray, k: int) -> np.ndarray:
    """Type-7 quantiles at ``0, 1/k, ..., 1``, shape ``(k + 1,)``."""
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
    ) -> None:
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
            "method": "quantile",
            "variables": {
                v: {"edges": self._edges[v].tolist(), "labels": list(self._labels[v])}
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
                {k: v["edges"] for k, v in vs.items()}, {k: v["labels"] for k, v in vs.items()}
            )
        except (KeyError, TypeError, AttributeError) as exc:
            msg = f"malformed discretizer description: missing or bad field {exc}"
            raise DiscretizationError(msg) from exc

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
        )

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        inner = ", ".join(f"{v}: {self.n_intervals(v)}" for v in self._edges)
        return f"Discretizer({inner})"


def discretize(values, breaks: int | Mapping[str, int]) -> Discretizer:
    """Learn quantile breaks from training data.

    Parameters
    ----------
    values
        A DataFrame or mapping ``name -> 1-D array`` of continuous values (no NaN).
    breaks
        Number of intervals, for all variables or per variable (``{name: k}``; every
        variable of ``values`` must be listed).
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
    edges = {}
    for name, v in cols.items():
        k = per[name]
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 2:
            msg = f"variable {name!r}: number of intervals must be an integer >= 2, got {k!r}"
            raise DiscretizationError(msg)
        arr = np.asarray(v, dtype=np.float64)
        if arr.ndim != 1 or arr.size == 0:
            msg = f"variable {name!r}: expected a non-empty 1-D array, got shape {arr.shape}"
            raise DiscretizationError(msg)
        if np.isnan(arr).any():
            msg = f"variable {name!r}: {int(np.isnan(arr).sum())} NaN value(s); remove them first"
            raise DiscretizationError(msg)
        edges[name] = quantile_breaks(arr, int(k))
    return Discretizer(edges)

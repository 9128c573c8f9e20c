"""The treatment state space: one interval index per variable the robot sets.

A *state* is a tuple of interval indices, one per treatment variable in model order
(``xOff_1, yOff_1, dropOff_1, xOff_2, ...``); states are also numbered by their C-order flat
index over the grid ``shape``. Continuous values map to intervals by bnlearn's rule: the
first interval is closed ``[c0, c1]``, the others are ``(c_k-1, c_k]``, and values outside the
training range fall into the first or last interval. Each variable also has a *range*, the
values a model accepts (by default the experiment's support, :data:`stackfix.variables.SUPPORT`,
widened to the training range): an action outside it is refused, naming the range, unless the
caller asks to clip it. This module uses the standard library only: the table-query path of
``stackfix`` must start fast.
"""

from __future__ import annotations

import math
from bisect import bisect_left
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from itertools import pairwise
from typing import Any

from search.core.actions import Treatments, check_action
from search.core.errors import InputError
from stackfix.variables import CUBE_TREATMENTS, SUPPORT, cube_of, treatment_of

__all__ = ["StateSpace"]


@dataclass(frozen=True)
class StateSpace(Treatments):
    """Names, interval edges, labels and midpoints of the treatment variables.

    ``edges[i]`` has ``n_i + 1`` increasing breaks (metres) for the ``n_i`` intervals of
    ``names[i]``; ``labels[i]`` and ``midpoints[i]`` have ``n_i`` entries. ``ranges[i]`` is
    ``(lo, hi)``, the values accepted for ``names[i]``; None gives :meth:`default_range`.
    """

    names: tuple[str, ...]
    edges: tuple[tuple[float, ...], ...]
    labels: tuple[tuple[str, ...], ...]
    midpoints: tuple[tuple[float, ...], ...]
    ranges: tuple[tuple[float, float] | None, ...] | None = None

    def __post_init__(self) -> None:
        if not self.names:
            msg = "a state space needs at least one treatment variable"
            raise InputError(msg)
        if len(set(self.names)) != len(self.names):
            msg = f"duplicate treatment variables in {list(self.names)}"
            raise InputError(msg)
        order = [
            (cube_of(n), CUBE_TREATMENTS.index(k)) for n in self.names if (k := treatment_of(n))
        ]
        if order != sorted(order):
            msg = (
                f"treatment variables {list(self.names)} are not in model order (cube by "
                "cube: xOff, yOff, dropOff)"
            )
            raise InputError(msg)
        for name, e, lab, mid in zip(
            self.names, self.edges, self.labels, self.midpoints, strict=True
        ):
            if len(e) < 3 or len(lab) != len(e) - 1 or len(mid) != len(e) - 1:
                msg = (
                    f"{name}: {len(e)} edges, {len(lab)} labels and {len(mid)} midpoints do not "
                    "describe at least two intervals"
                )
                raise InputError(msg)
            if not all(math.isfinite(v) for v in e) or any(a >= b for a, b in pairwise(e)):
                msg = f"{name}: interval edges {list(e)} are not finite and increasing"
                raise InputError(msg)
            outside = [m for k, m in enumerate(mid) if not e[k] <= m <= e[k + 1]]
            if outside:
                msg = f"{name}: midpoint {outside[0]!r} lies outside its interval"
                raise InputError(msg)
        given = self.ranges if self.ranges is not None else (None,) * len(self.names)
        if len(given) != len(self.names):
            msg = f"{len(given)} ranges for {len(self.names)} treatment variables"
            raise InputError(msg)
        ranges = []
        for name, e, r in zip(self.names, self.edges, given, strict=True):
            lo, hi = self.default_range(name, e) if r is None else (float(r[0]), float(r[1]))
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= e[0] and e[-1] <= hi):
                msg = (
                    f"{name}: range [{lo:g}, {hi:g}] does not hold its intervals "
                    f"[{e[0]:g}, {e[-1]:g}]"
                )
                raise InputError(msg)
            ranges.append((lo, hi))
        object.__setattr__(self, "ranges", tuple(ranges))
        object.__setattr__(self, "_pos", {n: i for i, n in enumerate(self.names)})
        # Derived once: a robot's query path reads them for every action.
        object.__setattr__(self, "_shape", tuple(len(lab) for lab in self.labels))
        object.__setattr__(self, "_size", math.prod(self._shape))

    @staticmethod
    def default_range(name: str, edges: Sequence[float]) -> tuple[float, float]:
        """The experiment's support of ``name``'s kind, widened to its training range."""
        lo, hi = SUPPORT.get(treatment_of(name) or "", (edges[0], edges[-1]))
        return (min(lo, edges[0]), max(hi, edges[-1]))

    @property
    def shape(self) -> tuple[int, ...]:
        return self._shape

    @property
    def size(self) -> int:
        return self._size

    # ----------------------------------------------------------------- values
    def parse_values(self, values: Mapping[str, object], clip: bool = False) -> dict[str, float]:
        """Validate one parametrization: every treatment variable, nothing else, finite numbers
        inside their ranges (or, with ``clip``, moved to the nearest end of the range)."""
        return check_action(values, self.names, self.ranges, clip)

    def interval(self, name: str, value: float) -> int:
        """Interval index of ``value`` for variable ``name`` (bnlearn's closed-right rule).

        Examples
        --------
        >>> space = StateSpace(("xOff_1",), ((-0.03, 0.0, 0.03),), (("a", "b"),), ((-0.01, 0.01),))
        >>> space.interval("xOff_1", 0.0), space.interval("xOff_1", 0.001)
        (0, 1)
        """
        return _interval(self.edges[self.position(name)], value)

    def state_of(self, values: Mapping[str, float]) -> tuple[int, ...]:
        """The state of one action (every treatment variable's interval index).

        Examples
        --------
        >>> space = StateSpace(("xOff_1",), ((-0.03, 0.0, 0.03),), (("a", "b"),), ((-0.01, 0.01),))
        >>> space.state_of({"xOff_1": 0.02})
        (1,)
        """
        return tuple(_interval(e, values[n]) for n, e in zip(self.names, self.edges, strict=True))

    def states_of(self, values: Mapping[str, Any]):
        """The states of many actions at once, by the same rule as :meth:`state_of`.

        Parameters
        ----------
        values
            Every treatment variable -> an array of values (metres), one per action.

        Returns
        -------
        numpy.ndarray
            ``(n, len(names))`` interval indices (int64).

        Examples
        --------
        >>> space = StateSpace(("xOff_1",), ((-0.03, 0.0, 0.03),), (("a", "b"),), ((-0.01, 0.01),))
        >>> space.states_of({"xOff_1": [-0.05, 0.0, 0.001]}).ravel().tolist()
        [0, 0, 1]
        """
        import numpy as np

        n = len(np.asarray(values[self.names[0]]))
        out = np.empty((n, len(self.names)), dtype=np.int64)
        for i, (name, e) in enumerate(zip(self.names, self.edges, strict=True)):
            # searchsorted "left" over the inner breaks is bisect_left's rule, for arrays
            inner = np.asarray(e[1:-1], dtype=np.float64)
            out[:, i] = np.searchsorted(inner, np.asarray(values[name], dtype=np.float64))
        return out

    def flat_of(self, states):
        """The flat (C-order) indices of ``(n, k)`` states (:meth:`flat` for arrays).

        Examples
        --------
        >>> space = StateSpace(
        ...     ("xOff_1", "yOff_1"),
        ...     ((0.0, 1.0, 2.0), (0.0, 1.0, 2.0, 3.0)),
        ...     (("a", "b"), ("c", "d", "e")),
        ...     ((0.5, 1.5), (0.5, 1.5, 2.5)),
        ...     ((0.0, 2.0), (0.0, 3.0)),
        ... )
        >>> space.flat_of([[0, 0], [1, 2]]).tolist()
        [0, 5]
        """
        import numpy as np

        return np.ravel_multi_index(tuple(np.asarray(states, dtype=np.int64).T), self._shape)

    def flat(self, state: Sequence[int]) -> int:
        i = 0
        for k, n in zip(state, self._shape, strict=True):
            i = i * n + int(k)
        return i

    def unflat(self, index: int) -> tuple[int, ...]:
        out = []
        index = int(index)
        for n in reversed(self._shape):
            index, k = divmod(index, n)
            out.append(k)
        return tuple(reversed(out))

    def interval_labels(self, state: Sequence[int]) -> dict[str, str]:
        return {
            n: self.labels[i][k] for i, (n, k) in enumerate(zip(self.names, state, strict=True))
        }

    # ------------------------------------------------------------------- JSON
    def to_json(self) -> dict:
        out = {
            "names": list(self.names),
            "edges": [list(e) for e in self.edges],
            "labels": [list(lab) for lab in self.labels],
            "midpoints": [list(m) for m in self.midpoints],
        }
        # default ranges are left out, so files (and fingerprints) of older models stay equal
        pairs = zip(self.names, self.edges, strict=True)
        defaults = tuple(self.default_range(n, e) for n, e in pairs)
        if self.ranges != defaults:
            out["ranges"] = [list(r) for r in self.ranges]
        return out

    @classmethod
    def from_json(cls, obj) -> StateSpace:
        try:
            return cls(
                tuple(str(n) for n in obj["names"]),
                tuple(tuple(float(v) for v in e) for e in obj["edges"]),
                tuple(tuple(str(v) for v in lab) for lab in obj["labels"]),
                tuple(tuple(float(v) for v in m) for m in obj["midpoints"]),
                None
                if obj.get("ranges") is None
                else tuple((float(lo), float(hi)) for lo, hi in obj["ranges"]),
            )
        except (KeyError, TypeError, ValueError) as exc:
            msg = f"malformed state space: {exc}"
            raise InputError(msg) from None


def _interval(edges: Sequence[float], value: float) -> int:
    # bisect_left over the inner breaks counts those strictly below value: value == c_k stays
    # in interval k-1 (right-closed), anything past either end is in the end interval.
    return bisect_left(edges, value, 1, len(edges) - 1) - 1

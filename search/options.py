"""Search options shared by the model path and the table path.

Two thresholds (DESIGN.md, decided 2026-12-14): a plan is *flagged* when its success
probability is not above ``epsilon`` (0.8, the paper's); a flagged plan is corrected to the
closest state with ``p > target`` (``target >= epsilon``; target = epsilon is the paper's rule)
whose CPT cells rest on at least ``min_support`` training rows (BDeu with iss 1 makes a cell
with one tower look certain). The tie-break picks among equally close corrections. A model
file stores its chosen :class:`SearchOptions`, so a table built from it with no further options
is the table used in the results.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import StrEnum

from search.errors import InputError

__all__ = ["DEFAULT_EPSILON", "SearchOptions", "TieBreak", "check_epsilon"]

DEFAULT_EPSILON = 0.8  # the paper's threshold in its Table 6 examples


class TieBreak(StrEnum):
    """Which of several equally close successful states is the answer."""

    FIRST = "first"  # the paper's: the first one the BFS finds
    BEST = "best"  # the highest success probability (then first found)

    @classmethod
    def parse(cls, value) -> TieBreak:
        try:
            return cls(value)
        except ValueError:
            msg = f"unknown tie-break {value!r}; known: {[t.value for t in cls]}"
            raise InputError(msg) from None


def check_epsilon(epsilon) -> float:
    """``epsilon`` as a float in the open interval (0, 1), else an :class:`InputError`."""
    try:
        eps = float(epsilon)
    except (TypeError, ValueError):
        msg = f"epsilon must be a number in (0, 1), got {epsilon!r}"
        raise InputError(msg) from None
    if not 0 < eps < 1:
        msg = f"epsilon must be in (0, 1), got {epsilon!r}"
        raise InputError(msg)
    return eps


@dataclass(frozen=True)
class SearchOptions:
    """Flag threshold, correction target, least support of a target, tie-break rule."""

    epsilon: float = DEFAULT_EPSILON
    target: float | None = None  # None: epsilon (the paper's single threshold)
    min_support: int = 0
    tie_break: TieBreak = TieBreak.FIRST

    def __post_init__(self) -> None:
        object.__setattr__(self, "epsilon", check_epsilon(self.epsilon))
        target = self.epsilon if self.target is None else self.target
        try:
            target = float(target)
        except (TypeError, ValueError):
            msg = f"target must be a number in [epsilon, 1), got {self.target!r}"
            raise InputError(msg) from None
        if not (math.isfinite(target) and self.epsilon <= target < 1):
            msg = f"target must be in [epsilon, 1) = [{self.epsilon:g}, 1), got {self.target!r}"
            raise InputError(msg)
        object.__setattr__(self, "target", target)
        if (
            isinstance(self.min_support, bool)
            or not isinstance(self.min_support, int)
            or self.min_support < 0
        ):
            msg = f"min_support must be an integer >= 0, got {self.min_support!r}"
            raise InputError(msg)
        object.__setattr__(self, "tie_break", TieBreak.parse(self.tie_break))

    def replace(self, **changes) -> SearchOptions:
        """A copy with some options changed (``None`` values keep the current one)."""
        changes = {k: v for k, v in changes.items() if v is not None}
        if "epsilon" in changes and "target" not in changes and self.target == self.epsilon:
            changes["target"] = None  # a target that followed epsilon keeps following it
        return replace(self, **changes)

    def to_json(self) -> dict:
        return {
            "epsilon": self.epsilon,
            "target": self.target,
            "min_support": self.min_support,
            "tie_break": self.tie_break.value,
        }

    @classmethod
    def from_json(cls, obj) -> SearchOptions:
        if obj is None:
            return cls()
        if not isinstance(obj, dict):
            msg = f"search options must be an object, got {type(obj).__name__}"
            raise InputError(msg)
        unknown = sorted(set(obj) - {"epsilon", "target", "min_support", "tie_break"})
        if unknown:
            msg = f"unknown search option(s) {unknown}"
            raise InputError(msg)
        return cls(**obj)

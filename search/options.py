"""Search options shared by the model path and the table path: epsilon and the tie-break rule.

Standard library only, so reading a table (and checking that a query's options match the
table's) does not import numpy.
"""

from __future__ import annotations

from enum import StrEnum

from search.errors import InputError

__all__ = ["DEFAULT_EPSILON", "TieBreak", "check_epsilon"]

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

"""The rules every learner's structure search shares (PC-stable's significance level and its
largest conditioning set), written once with one wording for both model kinds."""

from __future__ import annotations

from search.core.errors import InputError

__all__ = ["check_alpha", "check_max_sx"]


def _number(value) -> bool:
    return not isinstance(value, bool) and isinstance(value, int | float)


def check_alpha(value) -> float:
    """PC-stable's significance level, in (0, 1).

    Examples
    --------
    >>> check_alpha(0.01)
    0.01
    >>> check_alpha(2)
    Traceback (most recent call last):
    ...
    search.core.errors.InputError: alpha=2 is not in the open interval (0, 1)
    """
    if not _number(value) or not 0 < value < 1:
        msg = f"alpha={value!r} is not in the open interval (0, 1)"
        raise InputError(msg)
    return float(value)


def check_max_sx(value) -> int | None:
    """PC-stable's largest conditioning set: a whole number >= 0, or None (no limit).

    Examples
    --------
    >>> check_max_sx(2), check_max_sx(None)
    (2, None)
    >>> check_max_sx(-1)
    Traceback (most recent call last):
    ...
    search.core.errors.InputError: max_sx=-1: expected a whole number >= 0 or None (no limit)
    """
    if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 0):
        msg = f"max_sx={value!r}: expected a whole number >= 0 or None (no limit)"
        raise InputError(msg)
    return value

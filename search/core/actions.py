"""An action's values, checked once for every model, table and command.

One rule: every treatment variable and nothing else; each value a finite number; inside its
variable's range, or a :class:`search.RangeError` naming it (and its row, for many actions),
or with ``clip`` moved to the nearest end of the range. A command that takes ``--clip`` adds
that remedy to the message (``stackfix.cli``); the Python API does not name an option it
does not have. :class:`Treatments` is where a space's treatment variables sit, shared by the
interval space of a table model and the action space of a balance model.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from search.core.errors import InputError, RangeError

__all__ = ["Treatments", "check_action", "check_actions"]


def _names(values: Mapping[str, Any], names: Sequence[str]) -> None:
    known = set(names)
    unknown = [n for n in values if n not in known]
    if unknown:
        msg = f"unknown variable(s) {unknown}; treatment variables: {list(names)}"
        raise InputError(msg)
    missing = [n for n in names if n not in values]
    if missing:
        msg = f"missing value(s) for {missing}; give all of {list(names)}"
        raise InputError(msg)


def check_action(
    values: Mapping[str, object],
    names: Sequence[str],
    ranges: Sequence[tuple[float, float]],
    clip: bool = False,
) -> dict[str, float]:
    """One action as ``{name: float}`` in the order of ``names``.

    Parameters
    ----------
    values
        Every treatment variable -> a number (or its text).
    names, ranges
        The treatment variables and their ``(low, high)`` ranges, in one order.
    clip
        Move a value outside its range to the nearest end instead of refusing it.

    Returns
    -------
    dict
        name -> float.

    Examples
    --------
    >>> check_action({"x": "0.01", "d": 0.2}, ("x", "d"), ((-0.03, 0.03), (0.005, 0.1)), True)
    {'x': 0.01, 'd': 0.1}
    >>> check_action({"x": 0.04, "d": 0.05}, ("x", "d"), ((-0.03, 0.03), (0.005, 0.1)))
    Traceback (most recent call last):
    ...
    search.core.errors.RangeError: x=0.04 is outside its range [-0.03, 0.03] m
    """
    _names(values, names)
    out = {}
    for name, (lo, hi) in zip(names, ranges, strict=True):
        raw = values[name]
        try:
            x = float(raw)
        except (TypeError, ValueError):
            msg = f"{name}={raw!r} is not a number"
            raise InputError(msg) from None
        if not math.isfinite(x):
            msg = f"{name}={raw!r} is not a finite number"
            raise InputError(msg)
        if not lo <= x <= hi:
            if not clip:
                msg = f"{name}={raw!r} is outside its range [{lo:g}, {hi:g}] m"
                raise RangeError(msg)
            x = min(max(x, lo), hi)
        out[name] = x
    return out


def check_actions(
    values: Mapping[str, Any],
    names: Sequence[str],
    ranges: Sequence[tuple[float, float]],
    clip: bool = False,
) -> dict[str, Any]:
    """Many actions as ``{name: float64 array}`` (rows counted from 1 in every message).

    The same rule as :func:`check_action`, column by column: a value that is not finite is an
    :class:`search.InputError` whether or not ``clip`` is given (clipping would keep a NaN).

    Parameters
    ----------
    values
        Every treatment variable -> an array (or a number) of values.
    names, ranges
        The treatment variables and their ``(low, high)`` ranges, in one order.
    clip
        Move values outside their range to the nearest end instead of refusing them.

    Returns
    -------
    dict
        name -> float64 array of the shape given.

    Examples
    --------
    >>> vals = check_actions({"x": [0.0, 0.05]}, ("x",), ((-0.03, 0.03),), clip=True)
    >>> vals["x"].tolist()
    [0.0, 0.03]
    >>> check_actions({"x": [0.0, float("nan")]}, ("x",), ((-0.03, 0.03),), clip=True)
    Traceback (most recent call last):
    ...
    search.core.errors.InputError: row 2: x=nan is not a finite number
    """
    import numpy as np

    _names(values, names)
    out = {}
    for name, (lo, hi) in zip(names, ranges, strict=True):
        raw = values[name]
        try:
            v = np.asarray(raw, dtype=np.float64)
        except (TypeError, ValueError):
            msg = f"{name}={raw!r} is not a number"
            raise InputError(msg) from None
        for bad, what, error in (
            (~np.isfinite(v), "is not a finite number", InputError),
            (((v < lo) | (v > hi)) if not clip else None, None, RangeError),
        ):
            if bad is None or not bad.any():
                continue
            row = int(np.flatnonzero(bad.ravel())[0])
            where = f"row {row + 1}: " if v.ndim else ""
            what = what or f"is outside its range [{lo:g}, {hi:g}] m"
            msg = f"{where}{name}={float(v.ravel()[row])!r} {what}"
            raise error(msg)
        out[name] = np.clip(v, lo, hi) if clip else v
    return out


class Treatments:
    """Positions of a space's treatment variables (``names``, with ``_pos`` their index by
    name): what the interval space of a table model and the action space of a balance model
    share."""

    names: tuple[str, ...]
    _pos: dict[str, int]

    def position(self, name: str) -> int:
        """The position of ``name`` among the treatments (unknown: an :class:`InputError`)."""
        try:
            return self._pos[name]
        except KeyError:
            msg = f"unknown variable {name!r}; treatment variables: {list(self.names)}"
            raise InputError(msg) from None

    def axes(self, names: Iterable[str]) -> tuple[int, ...]:
        """Positions of ``names`` (unknown names are an :class:`InputError`), sorted."""
        return tuple(sorted({self.position(n) for n in names}))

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
import re
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from search.core.errors import InputError, RangeError

__all__ = [
    "Treatments",
    "as_evidence",
    "as_mapping",
    "as_names",
    "check_action",
    "check_actions",
]


def as_mapping(values: Any, what: str = "the action") -> Mapping[str, Any]:
    """``values`` as name -> value: a mapping as it is, a pandas Series by its index, a
    DataFrame by its columns; anything else an :class:`InputError` naming what it is.

    Examples
    --------
    >>> import pandas as pd
    >>> dict(as_mapping(pd.Series({"xOff_1": 0.01})))
    {'xOff_1': 0.01}
    >>> as_mapping([0.01, 0.0])  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    search.core.errors.InputError: the action must map each variable to its value (...), got a list
    """
    if isinstance(values, Mapping):
        return values
    kind = type(values).__name__
    if kind == "Series" and hasattr(values, "to_dict"):
        return values.to_dict()
    if kind == "DataFrame" and hasattr(values, "columns"):
        return {str(c): values[c].to_numpy() for c in values.columns}
    msg = (
        f"{what} must map each variable to its value (a dict, a pandas Series or DataFrame), "
        f"got a {kind}"
    )
    raise InputError(msg)


def as_names(names: Any, what: str) -> tuple[str, ...]:
    """Variable names: one name, or an iterable of them (never a name's characters).

    Examples
    --------
    >>> as_names("xOff_1", "fixed variable"), as_names(None, "fixed variable")
    (('xOff_1',), ())
    >>> as_names([1], "fixed variable")
    Traceback (most recent call last):
    ...
    search.core.errors.InputError: fixed variable 1 is not a name (text such as 'xOff_1')
    """
    if names is None:
        return ()
    if isinstance(names, str):
        return (names,)
    if isinstance(names, Mapping) or not isinstance(names, Iterable):
        msg = f"{what}s must be a name or a list of names, got a {type(names).__name__}"
        raise InputError(msg)
    out = tuple(names)
    bad = [n for n in out if not isinstance(n, str)]
    if bad:
        msg = f"{what} {bad[0]!r} is not a name (text such as 'xOff_1')"
        raise InputError(msg)
    return out


def as_evidence(evidence: Any) -> dict[str, str]:
    """Evidence as outcome -> level text: a mapping, or ``"onTop_1=1"`` assignments.

    Examples
    --------
    >>> as_evidence({"onTop_1": 1}), as_evidence(["onTop_1=1"])
    ({'onTop_1': '1'}, {'onTop_1': '1'})
    >>> as_evidence({"onTop_1": True, "onTop_2": 1.0})  # the same outcome, written otherwise
    {'onTop_1': '1', 'onTop_2': '1'}
    >>> as_evidence(["onTop_1"])  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    search.core.errors.InputError: evidence 'onTop_1' has no value: give ... or 'onTop_1=1'
    """
    if evidence is None:
        return {}
    if isinstance(evidence, Mapping):
        return {str(k): _level(v) for k, v in evidence.items()}
    out: dict[str, str] = {}
    for item in as_names(evidence, "evidence"):
        name, eq, value = item.partition("=")
        if not eq:
            msg = f"evidence {item!r} has no value: give {{{item!r}: '1'}} or '{item}=1'"
            raise InputError(msg)
        out[name.strip()] = value.strip()
    return out


def _level(value: Any) -> str:
    """An outcome's level as text: True and False as 1 and 0, a whole number without its
    decimals (``1``, ``1.0``, ``numpy.int64(1)`` all as ``"1"``)."""
    if isinstance(value, bool) or type(value).__name__ == "bool_":
        return "1" if value else "0"
    if isinstance(value, int | float) or hasattr(value, "item"):
        number = value.item() if hasattr(value, "item") else value
        if isinstance(number, int | float) and float(number).is_integer():
            return str(int(number))
    return str(value)


def _shown(raw: Any) -> str:
    """A value as a message shows it: its repr, cut to 40 characters."""
    text = repr(raw)
    return text if len(text) <= 40 else text[:37] + "..."


def _names(values: Mapping[str, Any], names: Sequence[str]) -> None:
    if not isinstance(values, Mapping):
        as_mapping(values)  # the one-line refusal of what is not a mapping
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
    >>> check_action({"x": "20mm", "d": "1cm"}, ("x", "d"), ((-0.03, 0.03), (0.005, 0.1)))
    {'x': 0.02, 'd': 0.01}
    >>> check_action({"x": "20", "d": "0.01"}, ("x", "d"), ((-0.03, 0.03), (0.005, 0.1)))
    ... # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    search.core.errors.InputError: x='20' is outside ...; for 20 mm give x=0.02 (or x=20mm)
    """
    values = as_mapping(values)
    _names(values, names)
    out = {}
    for name, (lo, hi) in zip(names, ranges, strict=True):
        raw = values[name]
        x = _metres(name, raw)
        if not lo <= x <= hi:
            if not clip and _looks_like_mm(raw, x, lo, hi):
                msg = (
                    f"{name}={raw!r} is outside its range [{lo:g}, {hi:g}] m: values are in "
                    f"metres unless a unit is given; for {raw} mm give {name}={x / 1000:g} "
                    f"(or {name}={raw.strip()}mm)"
                )
                raise InputError(msg)
            if not clip:
                msg = f"{name}={raw!r} is outside its range [{lo:g}, {hi:g}] m"
                raise RangeError(msg)
            x = min(max(x, lo), hi)
        out[name] = x
    return out


def _looks_like_mm(raw: Any, x: float, lo: float, hi: float) -> bool:
    """A bare number of a millimetre's size where metres were expected (``20`` for 0.02 m):
    no metre value of these ranges is 1 or more."""
    bare = isinstance(raw, str) and _UNIT.match(raw) and _UNIT.match(raw)[2] is None
    return bool(bare) and abs(x) >= 1 and lo <= x / 1000 <= hi


#: A number with an optional unit of length (metres when none is given).
_UNIT = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(mm|cm|m)?\s*$")
_METRES = {"mm": 1e-3, "cm": 1e-2, "m": 1.0, None: 1.0}


def _metres(name: str, raw: Any) -> float:
    """One value in metres: a number, or its text with an optional unit (``20mm``, ``2cm``,
    ``0.02m``, ``0.02``); anything else, or a value that is not finite, is an InputError."""
    if isinstance(raw, str) and (m := _UNIT.match(raw)):
        x = float(m[1]) * _METRES[m[2]]
    else:
        try:
            x = float(raw)
        except (TypeError, ValueError, OverflowError):
            msg = f"{name}={_shown(raw)} is not a number (metres, or with a unit: 20mm, 2cm)"
            raise InputError(msg) from None
    if not math.isfinite(x):
        msg = f"{name}={raw!r} is not a finite number"
        raise InputError(msg)
    return x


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

    values = as_mapping(values, "the actions")
    _names(values, names)
    out = {}
    shape = None
    for name, (lo, hi) in zip(names, ranges, strict=True):
        raw = values[name]
        try:
            v = np.asarray(raw, dtype=np.float64)
        except (TypeError, ValueError, OverflowError):
            msg = f"{name}={_shown(raw)} is not a number"
            raise InputError(msg) from None
        if v.ndim and shape is not None and v.shape != shape[1]:
            msg = (
                f"{name} has {v.shape[0] if v.ndim == 1 else v.shape} values but {shape[0]} has "
                f"{shape[1][0] if len(shape[1]) == 1 else shape[1]}; give every variable as many"
            )
            raise InputError(msg)
        if v.ndim and shape is None:
            shape = (name, v.shape)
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

"""Contrastive explanations: why an action fails, said as the difference to the closest success.

The paper compares the failing intervals with the closest successful ones and names the
variables that differ ("The first cube was stacked too far to the right."). Directions are
world axes: +x is right, -x left; for the drop height, a higher interval means "too high".
A sentence names the cube, the direction, the interval the value was in and the one it should
be in. Standard library only (used on the fast table-query path).
"""

from __future__ import annotations

import re
from collections.abc import Sequence

from search.paper.space import StateSpace

__all__ = ["change_sentence", "explain_change", "ordinal"]

_ORDINALS = (
    "first",
    "second",
    "third",
    "fourth",
    "fifth",
    "sixth",
    "seventh",
    "eighth",
    "ninth",
    "tenth",
)
_TREATMENT = re.compile(r"(xOff|yOff|dropOff)_(\d+)")

# (kind, current is above the solution) -> what went wrong
_DIRECTION = {
    ("xOff", True): "stacked too far to the right (+x)",
    ("xOff", False): "stacked too far to the left (-x)",
    ("yOff", True): "stacked too far in +y",
    ("yOff", False): "stacked too far in -y",
    ("dropOff", True): "dropped from too high",
    ("dropOff", False): "dropped from too low",
}


def ordinal(cube: int) -> str:
    """``1 -> "first"``; past ``tenth`` the number is spelled ``cube 11``."""
    return _ORDINALS[cube - 1] if 1 <= cube <= len(_ORDINALS) else f"number {cube}"


def change_sentence(name: str, current_label: str, solution_label: str, too_high: bool) -> str:
    """One sentence for one changed variable; ``too_high``: the current interval is above."""
    m = _TREATMENT.fullmatch(name)
    where = f"{name} in {current_label} instead of {solution_label}"
    if m is None:
        return f"{name} was in {current_label} instead of {solution_label}."
    kind, cube = m.group(1), int(m.group(2))
    return f"The {ordinal(cube)} cube was {_DIRECTION[kind, too_high]}: {where}."


def explain_change(space: StateSpace, current: Sequence[int], solution: Sequence[int]) -> list[str]:
    """Sentences for every variable whose interval differs, in treatment order (cube by cube).

    Parameters
    ----------
    space
        The treatment state space.
    current, solution
        The failing state and its correction.

    Returns
    -------
    list of str

    Examples
    --------
    >>> from search.paper.space import StateSpace
    >>> labels = (("left", "right"),)
    >>> space = StateSpace(("xOff_1",), ((-0.03, 0.0, 0.03),), labels, ((-0.01, 0.01),))
    >>> explain_change(space, (1,), (0,))
    ['The first cube was stacked too far to the right (+x): xOff_1 in right instead of left.']
    """
    out = []
    for i, (name, a, b) in enumerate(zip(space.names, current, solution, strict=True)):
        if a != b:
            out.append(change_sentence(name, space.labels[i][a], space.labels[i][b], a > b))
    return out

"""The variables of a stacking experiment, named once for simulation, learning and search.

For cube i = 1..N of a tower: the treatments ``xOff_i, yOff_i, dropOff_i`` (metres: horizontal
offsets from the settled centre of cube i-1, and the gap under the released cube) that the robot
sets, and the outcome ``onTop_i`` (the tower 0..i stands after stage i).
"""

from __future__ import annotations

import re

__all__ = [
    "SUPPORT",
    "CUBE_TREATMENTS",
    "cube_of",
    "cube_vars",
    "treatment_of",
    "outcome_names",
    "treatment_names",
]

#: The treatments of every cube, in the order of its variables (``xOff_k, yOff_k, dropOff_k``).
CUBE_TREATMENTS = ("xOff", "yOff", "dropOff")

#: The support of the paper's experiments (metres), the same for E1 and E2: the range of the
#: sampling distributions, and the range a model accepts an action in.
SUPPORT = {"xOff": (-0.03, 0.03), "yOff": (-0.03, 0.03), "dropOff": (0.005, 0.1)}

_NAME = re.compile(r"(xOff|yOff|dropOff|onTop)_([1-9]\d*)")


def cube_vars(cube: int) -> tuple[str, ...]:
    """``("xOff_k", "yOff_k", "dropOff_k")`` of cube ``k``."""
    return tuple(f"{kind}_{cube}" for kind in CUBE_TREATMENTS)


def treatment_names(n_cubes: int) -> tuple[str, ...]:
    """``xOff_1, yOff_1, dropOff_1, xOff_2, ...`` for a tower of ``n_cubes``."""
    return tuple(t for i in range(1, n_cubes + 1) for t in cube_vars(i))


def outcome_names(n_cubes: int) -> tuple[str, ...]:
    """``onTop_1 .. onTop_N``."""
    return tuple(f"onTop_{i}" for i in range(1, n_cubes + 1))


def treatment_of(name: str) -> str | None:
    """Which of :data:`CUBE_TREATMENTS` a variable is (``"xOff_2"`` -> ``"xOff"``); None for
    other names (outcomes, unknown names)."""
    m = _NAME.fullmatch(name)
    return m.group(1) if m and m.group(1) in CUBE_TREATMENTS else None


def cube_of(name: str) -> int:
    """The cube a treatment or outcome belongs to (``"xOff_2"`` -> 2); 0 for other names."""
    m = _NAME.fullmatch(name)
    return int(m.group(2)) if m else 0

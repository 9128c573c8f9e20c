"""The actions a balance model answers about: every treatment, a continuous value in its range."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from search.core.actions import Treatments, check_action

__all__ = ["ActionSpace"]


class ActionSpace(Treatments):
    """The actions a balance model answers about: every treatment, a continuous value in its
    range. What a table model calls a *state* (interval indices) is here the action itself.

    Examples
    --------
    >>> space = ActionSpace(("xOff_1", "yOff_1", "dropOff_1"), {"xOff_1": (-0.03, 0.03),
    ...     "yOff_1": (-0.03, 0.03), "dropOff_1": (0.005, 0.1)})
    >>> space.state_of(space.parse_values({"xOff_1": "0.01", "yOff_1": 0, "dropOff_1": 0.02}))
    (0.01, 0.0, 0.02)
    """

    def __init__(self, names: Sequence[str], ranges: Mapping[str, tuple[float, float]]) -> None:
        self.names = tuple(names)
        self.ranges = tuple(tuple(ranges[n]) for n in self.names)
        self._pos = {n: i for i, n in enumerate(self.names)}

    def parse_values(self, values: Mapping[str, object], clip: bool = False) -> dict[str, float]:
        """One action: every treatment, nothing else, finite numbers in range (or clipped)."""
        return check_action(values, self.names, self.ranges, clip)

    def state_of(self, values: Mapping[str, float]) -> tuple[float, ...]:
        return tuple(float(values[n]) for n in self.names)

    def states_of(self, values: Mapping[str, Any]) -> dict[str, np.ndarray]:
        return {n: np.asarray(values[n], dtype=np.float64) for n in self.names}

    def interval_labels(self, state) -> dict[str, str]:
        return {n: f"{1000 * v:.2f} mm" for n, v in zip(self.names, state, strict=True)}

"""How a balance model is learned: :class:`BalanceConfig`, checked when made and recorded in
the model."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from search.core.errors import InputError
from search.core.experiments import DEFAULT_EXPERIMENT, experiment_of
from search.core.goal import Goal
from search.core.structure import check_alpha, check_max_sx

__all__ = ["BalanceConfig"]


@dataclass(frozen=True)
class BalanceConfig:
    """How :func:`learn_balance` learns: recorded in the model from itself.

    Parameters
    ----------
    experiment
        ``"e1"`` or ``"e2"`` (the tower height and the support of the offsets).
    cubes
        The tower's height when it is not the experiment's (``BalanceConfig("e2", cubes=4)``
        learns 4-cube towers of E2's offsets); None: the experiment's.
    alpha, max_sx
        PC-stable's significance level and largest conditioning set (None: no limit).
    bins
        Quantile intervals of each derived node and drop for the structure's x2 tests.
    prior_sd
        The logistic CPDs' prior (:func:`bn.fit_logistic_and`).
    goal
        The goal (default ``onTop_N = 1``).
    drops
        Whitelist ``dropOff_k -> onTop_k`` for every stage (background knowledge: the impact
        of the cube dropped at stage k can tip that stage). The drop shifts a level's tipping
        point by a fraction of a millimetre, which x2 tests on quantile intervals do not see:
        PC-stable left ``dropOff_1`` out of E1's model at any interval count, and on held-out
        E1 drops catching 99.9% of the failures then cost 1.15% false alarms against 0.70%
        with the drop as a parent.

    Examples
    --------
    >>> BalanceConfig("e1").to_json()["max_sx"]
    2
    >>> BalanceConfig("e2", bins=1)
    Traceback (most recent call last):
    ...
    search.core.errors.InputError: bins must be an integer >= 2, got 1
    """

    experiment: str = DEFAULT_EXPERIMENT
    alpha: float = 0.05
    max_sx: int | None = 2
    bins: int = 5
    prior_sd: float = 10.0
    goal: Goal | None = None
    drops: bool = True
    cubes: int | None = None

    def __post_init__(self) -> None:
        experiment_of(self.experiment, self.cubes)
        check_alpha(self.alpha)
        check_max_sx(self.max_sx)
        b = self.bins
        if isinstance(b, bool) or not isinstance(b, int) or b < 2:
            msg = f"bins must be an integer >= 2, got {b!r}"
            raise InputError(msg)
        sd = self.prior_sd
        if (
            isinstance(sd, bool)
            or not isinstance(sd, int | float)
            or not math.isfinite(sd)
            or sd <= 0
        ):
            msg = f"prior_sd must be a positive number, got {sd!r}"
            raise InputError(msg)
        if not isinstance(self.drops, bool):
            msg = f"drops must be True or False, got {self.drops!r}"
            raise InputError(msg)

    def to_json(self) -> dict[str, Any]:
        from dataclasses import asdict

        out = asdict(self)
        out["goal"] = None if self.goal is None else self.goal.to_json()
        if self.cubes is None:  # the experiment's height: recorded as before
            del out["cubes"]
        return out

    @property
    def n_cubes(self) -> int:
        """The height of the towers learned."""
        return experiment_of(self.experiment, self.cubes).n_cubes

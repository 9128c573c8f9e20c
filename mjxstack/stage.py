"""What a backend returns for one stage of many towers."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


@dataclass
class StageResult:
    """Final state of ``n`` lanes after one stage.

    Attributes
    ----------
    qpos, qvel : numpy.ndarray
        (n, nq), (n, nv) state at which each lane's stage was decided.
    status : numpy.ndarray
        (n,) int8 lane status (:mod:`mjxstack.tower` codes).
    steps : numpy.ndarray
        (n,) int32 physics steps the lane took.
    rest_steps : numpy.ndarray
        (n,) int32 consecutive at-rest steps at the end (the settle window).
    paths : list of numpy.ndarray or None
        When recorded (native backend, ``record=True``), each lane's qpos at release and after
        every step until its stage was decided, (steps + 1, nq).
    """

    qpos: np.ndarray
    qvel: np.ndarray
    status: np.ndarray
    steps: np.ndarray
    rest_steps: np.ndarray
    paths: list[np.ndarray] | None = None


class StageRunner(Protocol):
    """Runs one stage (a fixed number of upper cubes) for any number of lanes."""

    n_upper: int

    def run(self, qpos0: np.ndarray, qvel0: np.ndarray, progress=None) -> StageResult:
        """Simulate every lane from its initial state until its stage is decided.

        ``progress(k)`` is called with the number of lanes decided since the last call.
        """
        ...

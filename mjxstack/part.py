"""One part of a data set as work: its rows in, their simulated frame and statistics out.

A :class:`PartWork` holds everything a part needs (the towers' offsets and row labels, the
physics, the backend and the batch size), so whoever runs it, a local worker process or a Ray
task on another node, needs no file and no plan of the job: the rows travel with the work.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd

from mjxstack.config import PhysicsConfig
from mjxstack.simulate import simulate

__all__ = ["PartWork", "compute_part", "env_steps"]


@dataclass(frozen=True, eq=False)
class PartWork:
    """The rows of one part and how to simulate them.

    Attributes
    ----------
    params
        (n, N, 3) offsets ``xOff_i, yOff_i, dropOff_i`` (m) of the part's towers.
    labels
        (n,) int64 ``sample`` labels of those rows.
    physics, backend, batch
        As :func:`mjxstack.simulate`.
    """

    params: np.ndarray
    labels: np.ndarray
    physics: PhysicsConfig
    backend: str
    batch: int


def compute_part(
    work: PartWork, progress: Callable[[int, int], None] | None = None
) -> tuple[pd.DataFrame, dict[str, float]]:
    """Simulate the rows of ``work``: the part's frame and its statistics (env-steps, wall
    time). The same code runs in a local worker and in a Ray task.

    Parameters
    ----------
    work
        The part's rows and settings.
    progress
        As :func:`mjxstack.simulate`.

    Returns
    -------
    tuple
        The frame (one row per tower, ``sample`` last) and ``{"env_steps", "wall_s"}``.
    """
    t0 = time.perf_counter()
    frame = simulate(
        work.params, work.physics, backend=work.backend, batch=work.batch, progress=progress
    )
    frame["sample"] = work.labels
    return frame, {
        "env_steps": env_steps(frame, work.params.shape[1], work.physics),
        "wall_s": time.perf_counter() - t0,
    }


def env_steps(frame: pd.DataFrame, n_cubes: int, physics: PhysicsConfig) -> float:
    """Simulation steps the frame's stages took, over all towers."""
    total = sum(np.nansum(frame[f"stageTime_{i}"].to_numpy()) for i in range(1, n_cubes + 1))
    return float(round(total / physics.timestep))

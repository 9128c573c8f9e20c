"""Simulating given towers: the physics of the closed loop.

:func:`resimulate` takes plans (a frame of ``xOff_i, yOff_i, dropOff_i`` and ``sample``, or an
(n, N, 3) array) and returns their simulated outcomes, one row per plan in the given order. It
runs the data-set job of ``mjxstack.rollout --params`` (worker processes, atomic parts), so a
large re-simulation uses every core and, kept in a ``store`` folder, resumes after an
interruption and is reused when the same plans are asked for again: each set of plans is a data
set named by the hash of its identity (plans, physics, backend).
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from mjxstack.config import PhysicsConfig
from mjxstack.dataset import identity_sha256, read_dataset
from mjxstack.params import check_params, params_from_frame
from mjxstack.run import Job, execute, plan, prepare

__all__ = ["resimulate"]

PART_SIZE = 2048  # smaller than a sampled data set's: re-simulations are often a few parts


def resimulate(
    plans: pd.DataFrame | np.ndarray,
    *,
    physics: PhysicsConfig | None = None,
    backend: str = "mjx",
    batch: int = 256,
    workers: int = 0,
    store: str | os.PathLike | None = None,
    cluster: str = "local",
    progress: Callable[[int, int], None] | None = None,
    log: Callable[[str], None] | None = None,
) -> pd.DataFrame:
    """Simulate the given towers.

    Args:
        plans: a frame with ``xOff_i, yOff_i, dropOff_i`` (i = 1..N, metres) and optionally
            ``sample`` (row labels, kept in the output), or an (n, N, 3) array.
        physics, backend, batch, workers: as ``mjxstack.rollout`` (default physics, MJX, one
            worker process per core).
        store: a folder keeping each re-simulated set of plans as a data set (resumable,
            reused by a later call with the same plans); default: a temporary folder.
        progress, log: as :func:`mjxstack.run.execute` (see :func:`mjxstack.rollout_progress`).
        cluster: ``"local"`` or ``"ray"`` (see :mod:`mjxstack.cluster`).

    Returns:
        The simulated data set (columns as ``mjxstack.simulate``, plus ``sample``), one row per
        plan, in the order given.
    """
    if isinstance(plans, pd.DataFrame):
        params, labels = params_from_frame(plans, None, "plans")
    else:
        params, labels = check_params(plans, None, "plans")
    job = Job(
        out="",
        params=params,
        labels=labels,
        physics=physics or PhysicsConfig(),
        backend=backend,
        batch=batch,
        workers=workers,
        part_size=PART_SIZE,
        force=False,
        cluster=cluster,
    )
    name = "resim-" + identity_sha256(plan(job).identity)[:20]
    with contextlib.ExitStack() as stack:
        folder = (
            Path(store)
            if store is not None
            else Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="mjxstack-resim-")))
        )
        job = dataclasses.replace(job, out=str(folder / name))
        execute(*prepare(job), progress=progress, log=log)
        return read_dataset(job.out)

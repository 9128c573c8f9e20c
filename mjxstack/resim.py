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

    The plans are run as a data-set job of ``mjxstack.rollout --params`` in parts of 2048
    rows; the data set is named ``resim-<hash>`` after its identity (plans, physics, backend),
    so a ``store`` that already holds it completes a partial run or reads it back.

    Parameters
    ----------
    plans : pandas.DataFrame or numpy.ndarray
        A frame with ``xOff_i, yOff_i, dropOff_i`` (i = 1..N, metres) and optionally
        ``sample`` (row labels, kept in the output), or an (n, N, 3) array (labels
        ``0..n-1``); checked as by :func:`mjxstack.params_from_frame`.
    physics, backend, batch, workers
        As ``mjxstack.rollout`` (default physics, MJX, one worker process per core; the
        native backend runs in this process, as ``mujoco.rollout`` uses every core).
    store : path-like, optional
        A folder keeping each re-simulated set of plans as a data set (resumable, reused by a
        later call with the same plans); default: a temporary folder.
    cluster : {"local", "ray"}
        Where the parts run (see :mod:`mjxstack.cluster`).
    progress, log : callable, optional
        As :func:`mjxstack.run.execute` (see :func:`mjxstack.rollout_progress`).

    Returns
    -------
    pandas.DataFrame
        The simulated data set (columns as :func:`mjxstack.simulate`, plus ``sample``), one
        row per plan, in the order given.

    Raises
    ------
    ParamsError
        For plans that are not valid towers (a missing column, an offset out of range, ...).
    ConfigError
        For an unknown backend or cluster, or a batch or worker count out of range.

    Examples
    --------
    >>> import os
    >>> import shutil, tempfile
    >>> import pandas as pd
    >>> plans = pd.DataFrame(
    ...     {"sample": [12, 5], "xOff_1": [0.0, 0.045], "yOff_1": [0.0, 0.0], "dropOff_1": 0.01}
    ... )
    >>> store = tempfile.mkdtemp()  # keeps the data set of these plans
    >>> towers = resimulate(plans, backend="native", store=store)
    >>> towers[["sample", "onTop_1", "status_1"]]
       sample  onTop_1 status_1
    0      12        1  settled
    1       5        0     fell
    >>> again = resimulate(plans, backend="native", store=store)  # read back, not re-run
    >>> again.equals(towers), len(os.listdir(store))
    (True, 1)
    >>> resimulate(plans, backend="bullet")
    Traceback (most recent call last):
    ...
    mjxstack.errors.ConfigError: unknown backend 'bullet'; known: ['mjx', 'native']
    >>> shutil.rmtree(store)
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

"""Towers, stage by stage: drop cube i on the settled cube i-1, read the outcome, go on.

``simulate(params)`` runs every stage for all towers still standing (failed towers are removed
before the next stage, so they cost nothing) and returns one row per tower: the parameters,
``onTop_i`` and per-stage diagnostics.  ``onTop_i`` is 1 iff after stage i has been decided the
whole tower 0..i stands; a failed stage stops the tower (later ``onTop`` are 0).  A stage whose
state became non-finite gives ``onTop = <NA>`` for it and every later stage: never a silent 0/1.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np
import pandas as pd

from mjxstack.config import PhysicsConfig
from mjxstack.errors import ConfigError
from mjxstack.stage import StageRunner
from mjxstack.tower import (
    Status,
    cube_poses,
    interpenetrating,
    release_pose,
    standing,
    tilt_deg,
)

BACKENDS = ("mjx", "native")


@functools.lru_cache(maxsize=16)
def runner(backend: str, n_upper: int, physics: PhysicsConfig, batch: int) -> StageRunner:
    """The (cached) stage runner of a backend; MJX is imported only when asked for."""
    if backend == "mjx":
        from mjxstack.mjx_backend import MjxStageRunner

        return MjxStageRunner(n_upper, physics, batch)
    if backend == "native":
        from mjxstack.native_backend import NativeStageRunner

        return NativeStageRunner(n_upper, physics, batch)
    msg = f"unknown backend {backend!r}; known: {list(BACKENDS)}"
    raise ConfigError(msg)


def simulate(
    params: np.ndarray,
    physics: PhysicsConfig,
    *,
    backend: str = "mjx",
    batch: int = 1024,
    progress: Callable[[int, int], None] | None = None,
    paths: list | None = None,
) -> pd.DataFrame:
    """Simulate towers.

    Each tower is built stage by stage: cube i is released at rest, axis-aligned, ``xOff_i,
    yOff_i`` (m) from the centre of the settled cube below and ``dropOff_i`` (m) above its top
    face, and the stage runs until the cubes come to rest, one falls, the state turns
    non-finite or the time limit passes. A tower whose stage failed is not simulated further.

    Parameters
    ----------
    params : array_like
        (n, N, 3) ``xOff_i, yOff_i, dropOff_i`` (m) of N upper cubes per tower.
    physics : PhysicsConfig
        Scene and solver options (:func:`mjxstack.default_physics`).
    backend : {"mjx", "native"}
        MuJoCo MJX (JAX, compiled once per scene and batch size) or native C MuJoCo
        (``mujoco.rollout``, no compilation).
    batch : int
        Lanes simulated together.
    progress : callable, optional
        ``progress(done, new_total)``: ``done`` stage rollouts were just decided;
        ``new_total`` rollouts were just added to the work (at the start of each stage).
    paths : list, optional
        A list to receive the recorded motion (native backend only): one entry per stage
        reached, ``{tower index: (steps + 1, nq) qpos of every body}``.

    Returns
    -------
    pandas.DataFrame
        One row per tower: for each i, ``xOff_i, yOff_i, dropOff_i, onTop_i`` (nullable Int8),
        then per stage ``x_i, y_i, z_i, qw_i, qx_i, qy_i, qz_i`` (settled world pose of cube i,
        m), ``tilt_i`` (deg), ``status_i`` (settled/fell/timeout/nonfinite/interpenetrating,
        empty if not reached; the last two leave ``onTop_i`` and later outcomes ``<NA>``),
        ``settleTime_i`` (s from release until the cubes came to rest; NaN if they did not),
        ``stageTime_i`` (s simulated), ``unsettled_i`` and ``nonfinite_i`` flags.

    Raises
    ------
    ConfigError
        For ``params`` not of shape (n, N, 3), an unknown backend, or ``paths`` with a backend
        other than ``"native"``.

    Examples
    --------
    >>> import numpy as np
    >>> from mjxstack import default_physics
    >>> params = np.array(  # three towers of two cubes, dropped from 1 cm
    ...     [
    ...         [[0.0, 0.0, 0.01], [0.0, 0.0, 0.01]],  # centred
    ...         [[0.0, 0.0, 0.01], [0.04, 0.0, 0.01]],  # cube 2: 4 cm off cube 1's centre
    ...         [[0.045, 0.0, 0.01], [0.0, 0.0, 0.01]],  # cube 1: 4.5 cm off the base's
    ...     ]
    ... )
    >>> paths = []
    >>> towers = simulate(params, default_physics(), backend="native", paths=paths)
    >>> towers[["onTop_1", "onTop_2", "status_1", "status_2"]]
       onTop_1  onTop_2 status_1 status_2
    0        1        1  settled  settled
    1        1        0  settled     fell
    2        0        0     fell     <NA>
    >>> round(float(towers["z_2"][0]), 3)  # cube 2's centre: 2.5 cm + two 5 cm cubes
    0.125
    >>> len(paths), sorted(paths[1])  # stage 2 was reached by towers 0 and 1 only
    (2, [0, 1])
    >>> simulate(params, default_physics(), paths=[])  # recording needs the native backend
    Traceback (most recent call last):
    ...
    mjxstack.errors.ConfigError: the motion of a tower is recorded with the native backend only
    """
    params = np.asarray(params, dtype=np.float64)
    if params.ndim != 3 or params.shape[2] != 3 or params.shape[1] < 1:
        msg = f"params of shape {params.shape}: expected (n, cubes, 3)"
        raise ConfigError(msg)
    n, n_cubes, _ = params.shape
    if paths is not None and backend != "native":
        msg = "the motion of a tower is recorded with the native backend only"
        raise ConfigError(msg)
    dt, window = physics.timestep, physics.window_steps
    cols: dict[str, object] = {}
    for i in range(1, n_cubes + 1):
        for k, kind in enumerate(("xOff", "yOff", "dropOff")):
            cols[f"{kind}_{i}"] = params[:, i - 1, k]
        cols[f"onTop_{i}"] = None  # placeholder keeps the column order
    on_top = np.zeros((n, n_cubes), dtype=np.int8)
    unknown = np.zeros((n, n_cubes), dtype=bool)
    diag: dict[str, np.ndarray] = {}
    alive = np.arange(n)
    qpos = (
        np.tile(np.array([0, 0, physics.half, 1, 0, 0, 0.0]), (n, 1))
        if physics.free_base
        else np.zeros((n, 0))
    )
    qvel = np.zeros((n, 6 if physics.free_base else 0))
    for i in range(1, n_cubes + 1):
        pose = np.full((n, 7), np.nan)
        status = np.full(n, None, dtype=object)
        settle_t = np.full(n, np.nan)
        stage_t = np.full(n, np.nan)
        if len(alive):
            if progress is not None:
                progress(0, len(alive))
            below = cube_poses(qpos[alive], i - 1, physics)[:, i - 1]
            q0 = np.concatenate(
                [qpos[alive], release_pose(below, params[alive, i - 1], physics)], 1
            )
            v0 = np.concatenate([qvel[alive], np.zeros((len(alive), 6))], 1)
            run = runner(backend, i, physics, batch)
            tick = (lambda k: progress(k, 0)) if progress else None
            res = (
                run.run(q0, v0, progress=tick, record=True)
                if paths is not None
                else run.run(q0, v0, progress=tick)
            )
            if paths is not None:
                paths.append(dict(zip(alive.tolist(), res.paths, strict=True)))
            # cubes inside each other: not a physical state, so no outcome (as non-finite)
            inside = (res.status != Status.NONFINITE) & interpenetrating(res.qpos, i, physics)
            res.status[inside] = Status.INTERPENETRATING
            impossible = (res.status == Status.NONFINITE) | inside
            ok = standing(res.qpos, i, physics) & (res.status != Status.FELL) & ~impossible
            on_top[alive, i - 1] = ok
            unknown[alive, i - 1] = impossible
            pose[alive] = cube_poses(res.qpos, i, physics)[:, i]
            status[alive] = [Status(int(s)).label for s in res.status]
            settled = res.status == Status.SETTLED
            settle_t[alive] = np.where(settled, (res.steps - window) * dt, np.nan)
            stage_t[alive] = res.steps * dt
            new_q, new_v = np.zeros((n, res.qpos.shape[1])), np.zeros((n, res.qvel.shape[1]))
            new_q[alive], new_v[alive] = res.qpos, res.qvel
            qpos, qvel = new_q, new_v
            diag[f"_timeout_{i}"] = np.isin(np.arange(n), alive[res.status == Status.TIMEOUT])
            alive = alive[ok]
        else:
            qpos = np.zeros((n, qpos.shape[1] + 7))
            qvel = np.zeros((n, qvel.shape[1] + 6))
            diag[f"_timeout_{i}"] = np.zeros(n, bool)
        for name, k in zip(("x", "y", "z", "qw", "qx", "qy", "qz"), range(7), strict=True):
            diag[f"{name}_{i}"] = pose[:, k]
        with np.errstate(invalid="ignore"):
            diag[f"tilt_{i}"] = tilt_deg(pose[:, 3:])
        diag[f"status_{i}"] = status
        diag[f"settleTime_{i}"] = settle_t
        diag[f"stageTime_{i}"] = stage_t
    # A non-finite stage leaves this and every later outcome unknown.
    unknown = np.cumsum(unknown, axis=1) > 0
    for i in range(1, n_cubes + 1):
        cols[f"onTop_{i}"] = pd.array(
            np.where(unknown[:, i - 1], pd.NA, on_top[:, i - 1]), dtype="Int8"
        )
    for i in range(1, n_cubes + 1):
        for name in (
            "x",
            "y",
            "z",
            "qw",
            "qx",
            "qy",
            "qz",
            "tilt",
            "status",
            "settleTime",
            "stageTime",
        ):
            cols[f"{name}_{i}"] = diag[f"{name}_{i}"]
        cols[f"unsettled_{i}"] = diag[f"_timeout_{i}"]
        cols[f"nonfinite_{i}"] = np.asarray(
            diag[f"status_{i}"] == Status.NONFINITE.label, dtype=bool
        )
    frame = pd.DataFrame(cols)
    for i in range(1, n_cubes + 1):
        frame[f"status_{i}"] = frame[f"status_{i}"].astype("string")
    return frame

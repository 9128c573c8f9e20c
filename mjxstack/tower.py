"""Geometry of a tower and the per-step lane status, written once for numpy and jax.numpy.

A *lane* simulates one tower through one stage.  After every physics step its status is updated
from ``qpos``/``qvel``: it stays ``RUNNING`` until the cubes have been at rest for the settle
window (``SETTLED``), a cube has dropped below the centre of the cube under it (``FELL``: it has
left the tower and cannot come back, so the stage is decided), the state is not finite
(``NONFINITE``), or the stage time limit is reached (``TIMEOUT``).  Inside jit, failure is data:
the functions take the array module ``xp`` so the MJX and the native backend share the logic.

*At rest* is judged on the pose over the window, not on the speed at each step: the cubes are
at rest when none of them has moved more than ``settle_lin * settle_window`` nor turned more
than ``settle_ang * settle_window`` since the window began. A resting stack of two or three
cubes in native MuJoCo keeps vibrating in its contacts (about 0.1 rad/s and 3 mm/s at 1 ms,
with an amplitude of some 0.02 mm), so a test of the instantaneous speed never let 4% of such
stacks settle; their pose stays put, and that is what the window checks.
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import Any, NamedTuple

import numpy as np

from mjxstack.config import PhysicsConfig


class Status(IntEnum):
    """The status of a lane; an int8 code inside jit, its :attr:`label` in data sets."""

    RUNNING = 0
    SETTLED = 1
    FELL = 2
    NONFINITE = 3
    TIMEOUT = 4
    IDLE = 5  # a lane holding no tower
    INTERPENETRATING = 6  # found after a stage (never inside jit): cubes inside each other

    @property
    def label(self) -> str:
        """The name written in a data set's ``status_i`` column (``"settled"``, ...)."""
        return self.name.lower()


class Limits(NamedTuple):
    """The numbers of the status test, passed as values (inside jit: traced, so changing the
    physics does not recompile).

    ``half`` (m): half a cube; ``settle_lin`` (m/s), ``settle_ang`` (rad/s): the mean speeds
    over the window below which the cubes are at rest; ``window_steps``: at-rest steps that
    settle a stage; ``max_steps``: steps at the time limit; ``timestep`` (s).
    """

    half: Any
    settle_lin: Any
    settle_ang: Any
    window_steps: Any
    max_steps: Any
    timestep: Any

    @classmethod
    def of(cls, physics: PhysicsConfig) -> Limits:
        return cls(
            physics.half,
            physics.settle_lin,
            physics.settle_ang,
            physics.window_steps,
            physics.max_steps,
            physics.timestep,
        )


def n_bodies(n_upper: int, free_base: bool) -> int:
    """Free bodies in the scene with ``n_upper`` upper cubes."""
    return n_upper + (1 if free_base else 0)


def centre_z(xp: Any, qpos: Any, j: int, free_base: bool, half: Any) -> Any:
    """World z of cube ``j``'s centre (``j = 0`` is ``CubeDown``); ``qpos`` is (..., nq)."""
    if j == 0 and not free_base:
        return xp.zeros(qpos.shape[:-1], dtype=qpos.dtype) + half
    b = j - 1 + (1 if free_base else 0)
    return qpos[..., 7 * b + 2]


def step_status(
    xp: Any,
    qpos: Any,
    qvel: Any,
    anchor: Any,
    counter: Any,
    steps: Any,
    status: Any,
    n_upper: int,
    free_base: bool,
    limits: Limits,
) -> tuple[Any, Any, Any, Any]:
    """Advance the lane bookkeeping by one step taken from a ``RUNNING`` state.

    Parameters
    ----------
    xp : module
        The array namespace: ``numpy`` (native backend) or ``jax.numpy`` (MJX).
    qpos, qvel : array
        (..., nq), (..., nv) state after the step.
    anchor : array
        (..., nq) the pose when the current at-rest run began.
    counter : array
        (...) steps since ``anchor`` with every cube near its anchored pose.
    steps : array
        (...) steps taken before this one.
    status : array
        (...) status before this step; only ``RUNNING`` lanes change.
    n_upper, free_base : int, bool
        The scene (static: they fix the shapes).
    limits : Limits
        The thresholds (numbers or traced scalars).

    Returns
    -------
    (anchor, counter, steps, status) : tuple of arrays
        The bookkeeping after the step. A cube that moved more than ``settle_lin * window``
        (m) or turned more than ``settle_ang * window`` (rad) from the anchor restarts the
        run: the anchor becomes this pose and the counter 0.
    """
    running = status == Status.RUNNING
    nb = n_bodies(n_upper, free_base)
    q = qpos.reshape(qpos.shape[:-1] + (nb, 7))
    a = anchor.reshape(anchor.shape[:-1] + (nb, 7))
    window = limits.window_steps * limits.timestep
    moved = xp.sqrt(xp.sum((q[..., :3] - a[..., :3]) ** 2, axis=-1))
    # |q - q_anchor| is half the rotation angle for small turns (quaternions vary smoothly
    # along a path, so no sign flip within a window)
    turned = 2.0 * xp.sqrt(xp.sum((q[..., 3:] - a[..., 3:]) ** 2, axis=-1))
    near = xp.all(
        (moved < limits.settle_lin * window) & (turned < limits.settle_ang * window), axis=-1
    )
    finite = xp.all(xp.isfinite(qpos), axis=-1) & xp.all(xp.isfinite(qvel), axis=-1)
    fell = xp.zeros(qpos.shape[:-1], dtype=bool)
    for j in range(1, n_upper + 1):
        fell = fell | (
            centre_z(xp, qpos, j, free_base, limits.half)
            < centre_z(xp, qpos, j - 1, free_base, limits.half)
        )
    new_counter = xp.where(near, counter + 1, 0)
    new_anchor = xp.where(near[..., None], anchor, qpos)
    new_steps = steps + 1
    new_status = xp.where(
        ~finite,
        Status.NONFINITE,
        xp.where(
            fell,
            Status.FELL,
            xp.where(
                new_counter >= limits.window_steps,
                Status.SETTLED,
                xp.where(new_steps >= limits.max_steps, Status.TIMEOUT, Status.RUNNING),
            ),
        ),
    )
    return (
        xp.where(running[..., None], new_anchor, anchor),
        xp.where(running, new_counter, counter),
        xp.where(running, new_steps, steps),
        xp.where(running, new_status, status).astype(status.dtype),
    )


def up_axis_cos(quat: np.ndarray) -> np.ndarray:
    """Cosine of the angle between world z and the cube axis nearest to it; quat (..., 4) wxyz."""
    w, x, y, z = (quat[..., i] for i in range(4))
    zrow = np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1)
    norm = np.sum(quat * quat, axis=-1)
    return np.max(np.abs(zrow), axis=-1) / np.where(norm > 0, norm, 1.0)


def cube_poses(qpos: np.ndarray, n_upper: int, physics: PhysicsConfig) -> np.ndarray:
    """(..., n_upper + 1, 7) world poses (x, y, z, qw, qx, qy, qz) of cubes 0..n_upper."""
    lead = qpos.shape[:-1]
    base = np.broadcast_to(
        np.array([0, 0, physics.half, 1, 0, 0, 0], dtype=qpos.dtype), lead + (7,)
    )
    q = qpos.reshape(lead + (-1, 7))
    if physics.free_base:
        return q[..., : n_upper + 1, :]
    return np.concatenate([base[..., None, :], q[..., :n_upper, :]], axis=-2)


def standing(qpos: np.ndarray, n_upper: int, physics: PhysicsConfig) -> np.ndarray:
    """(...) bool: every cube 0..n_upper rests on the one below it, upright and within its face.

    Cube j stands on cube j-1 when their centres are one cube height apart (within
    ``on_top_tol`` of a cube), j's centre lies over j-1's top face, and j's nearest-to-vertical
    axis is tilted by less than ``upright_deg``.  A free ``CubeDown`` must stand upright on the
    table.  Non-finite poses never stand.
    """
    poses = cube_poses(qpos, n_upper, physics)
    size, half = physics.cube_size, physics.half
    cos_lim = math.cos(math.radians(physics.upright_deg))
    ok = np.all(np.isfinite(poses.reshape(poses.shape[:-2] + (-1,))), axis=-1)
    with np.errstate(invalid="ignore"):
        if physics.free_base:
            ok &= np.abs(poses[..., 0, 2] - half) < physics.on_top_tol * size
            ok &= up_axis_cos(poses[..., 0, 3:]) >= cos_lim
        for j in range(1, n_upper + 1):
            d = poses[..., j, :3] - poses[..., j - 1, :3]
            ok &= np.abs(d[..., 2] - size) < physics.on_top_tol * size
            ok &= (np.abs(d[..., 0]) <= half) & (np.abs(d[..., 1]) <= half)
            ok &= up_axis_cos(poses[..., j, 3:]) >= cos_lim
    return ok


def tilt_deg(quat: np.ndarray) -> np.ndarray:
    """Tilt (degrees) of the cube axis nearest to world z; quat (..., 4) wxyz."""
    return np.degrees(np.arccos(np.clip(up_axis_cos(quat), -1.0, 1.0)))


#: Share of a cube size by which two cubes in contact (or ``CubeDown`` and the table) may
#: overlap before their state counts as physically impossible; MuJoCo's soft contacts
#: penetrate well under 1 mm.
INTERPENETRATION_TOL = 0.2


def interpenetrating(qpos: np.ndarray, n_upper: int, physics: PhysicsConfig) -> np.ndarray:
    """(...) bool: two bodies that collide with each other lie inside each other.

    Only the pairs the scene has contacts for are checked: each cube and the cube directly
    below it, and a free ``CubeDown`` and the table. Two such cubes that do not overlap have
    centres at least one cube size apart (face to face; any rotation only adds), and a free
    base on the table has its centre at least half a size above it; a state closer than that
    by more than :data:`INTERPENETRATION_TOL` of a cube size is not a physical state, whatever
    the solver returned (e.g. at extreme friction).

    Bodies without contacts between them pass through each other by design (see
    :mod:`mjxstack.scene`): a cube that left the tower and falls through a lower cube, or
    through the table, has failed, and that is what its stage records. Non-finite poses are
    not counted here.
    """
    poses = cube_poses(qpos, n_upper, physics)[..., :3]
    size = physics.cube_size
    slack = INTERPENETRATION_TOL * size
    with np.errstate(invalid="ignore"):
        d = np.linalg.norm(poses[..., 1:, :] - poses[..., :-1, :], axis=-1)
        out = np.any(d < size - slack, axis=-1)
        if physics.free_base:
            out |= poses[..., 0, 2] < physics.half - slack
    return out


def release_pose(below: np.ndarray, offsets: np.ndarray, physics: PhysicsConfig) -> np.ndarray:
    """(..., 7) pose of a cube released at rest, axis-aligned, above a settled cube.

    Parameters
    ----------
    below : numpy.ndarray
        (..., 7) settled pose of the cube below (its centre is the reference).
    offsets : numpy.ndarray
        (..., 3) ``xOff, yOff, dropOff`` (m): horizontal offsets from the centre below, in
        world axes, and the gap between the released cube's bottom face and the top face of
        the cube below (the top face is taken one half-size above the settled centre).
    physics : PhysicsConfig
        The scene (its cube size).
    """
    out = np.zeros(offsets.shape[:-1] + (7,), dtype=np.float64)
    out[..., 0] = below[..., 0] + offsets[..., 0]
    out[..., 1] = below[..., 1] + offsets[..., 1]
    out[..., 2] = below[..., 2] + physics.cube_size + offsets[..., 2]
    out[..., 3] = 1.0
    return out

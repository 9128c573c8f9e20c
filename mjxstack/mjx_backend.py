"""MJX backend: one lane is one tower stage; ``jax.vmap`` over lanes, ``lax.scan`` over time.

The compiled unit is a *chunk*: reset the lanes flagged for refill to their initial states,
then take ``chunk_steps`` physics steps with the status test (:func:`mjxstack.tower.step_status`)
after each.  A lane's result is its state at the moment its stage was decided, captured inside
the loop, so it does not depend on the chunk length, the batch size or which other lanes share
the batch.  Between chunks the host harvests decided lanes
and refills them with waiting towers, so a batch is never held by its slowest lane.

One ``jax.jit`` per (number of cubes, batch size); the ``mjx.Model`` is a jit argument so that
values such as the timestep or friction do not recompile.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from mjxstack import jaxsetup
from mjxstack.config import PhysicsConfig
from mjxstack.scene import build_model
from mjxstack.stage import StageResult
from mjxstack.tower import IDLE, RUNNING, step_status

jaxsetup.configure()

import contextlib  # noqa: E402
import io  # noqa: E402

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402

# mujoco.mjx prints a notice to stdout when its optional Warp backend is not installed.
with contextlib.redirect_stdout(io.StringIO()):
    from mujoco import mjx  # noqa: E402

# Each (n_upper, physics, batch) gets one compiled chunk; count traces so tests can prove
# that a second batch of the same shape does not recompile.
TRACE_COUNT = {"chunk": 0}


def _lane_chunk(mx: Any, template: Any, d: Any, lane: tuple, reset: Any, qpos0: Any, qvel0: Any,
                *, n_upper: int, physics: PhysicsConfig, steps: int) -> tuple[Any, tuple]:
    """One lane: optional reset, then ``steps`` physics steps with the status test.

    The physics keeps stepping after the stage is decided (a vmapped lane costs the same either
    way, and freezing the whole ``Data`` with a select per step measured 22% slower); the state
    at the moment of decision is captured in ``lane``'s ``qpos``/``qvel`` instead.
    """
    TRACE_COUNT["chunk"] += 1
    fresh = template.replace(qpos=qpos0, qvel=qvel0)
    d = jax.tree.map(lambda a, b: jnp.where(reset, a, b), fresh, d)
    counter, nstep, status, qfin, vfin = lane
    counter = jnp.where(reset, 0, counter)
    nstep = jnp.where(reset, 0, nstep)
    status = jnp.where(reset, RUNNING, status).astype(jnp.int8)

    def body(carry: tuple, _: None) -> tuple[tuple, None]:
        d, counter, nstep, status, qfin, vfin = carry
        d = mjx.step(mx, d)
        was_running = status == RUNNING
        counter, nstep, status = step_status(jnp, d.qpos, d.qvel, counter, nstep, status,
                                             n_upper, physics)
        decided = was_running & (status != RUNNING)
        qfin = jnp.where(decided, d.qpos, qfin)
        vfin = jnp.where(decided, d.qvel, vfin)
        return (d, counter, nstep, status, qfin, vfin), None

    carry = (d, counter, nstep, status, qfin, vfin)
    (d, *lane_out), _ = jax.lax.scan(body, carry, None, length=steps)
    return d, tuple(lane_out)


class MjxStageRunner:
    """Runs stages of towers with ``n_upper`` cubes in MJX, ``batch`` lanes at a time."""

    def __init__(self, n_upper: int, physics: PhysicsConfig, batch: int = 1024) -> None:
        if batch < 1:
            msg = f"batch={batch!r}: expected an integer >= 1"
            raise ValueError(msg)
        self.n_upper, self.physics, self.batch = n_upper, physics, batch
        m = build_model(n_upper, physics)
        self.nq, self.nv = m.nq, m.nv
        self.mx = mjx.put_model(m)
        self.template = mjx.make_data(self.mx)
        self._chunk = _compiled_chunk(n_upper, physics)
        d0 = jax.tree.map(lambda x: jnp.broadcast_to(x, (batch,) + x.shape), self.template)
        self._d = jax.tree.map(jnp.array, d0)
        self._lane = (jnp.zeros(batch, jnp.int32), jnp.zeros(batch, jnp.int32),
                      jnp.full(batch, IDLE, jnp.int8), jnp.zeros((batch, self.nq)),
                      jnp.zeros((batch, self.nv)))

    def run(self, qpos0: np.ndarray, qvel0: np.ndarray, progress=None) -> StageResult:
        n, batch = len(qpos0), self.batch
        out = StageResult(
            qpos=np.zeros((n, self.nq)), qvel=np.zeros((n, self.nv)),
            status=np.zeros(n, np.int8), steps=np.zeros(n, np.int32),
            rest_steps=np.zeros(n, np.int32))
        job = np.full(batch, -1, np.int64)
        next_job = 0
        d, lane = self._d, self._lane
        while True:
            free = np.flatnonzero(job < 0)
            take = free[: max(0, min(len(free), n - next_job))]
            if len(take) == 0 and not np.any(job >= 0):
                break
            reset = np.zeros(batch, bool)
            reset[take] = True
            q0 = np.zeros((batch, self.nq))
            v0 = np.zeros((batch, self.nv))
            q0[take] = qpos0[next_job: next_job + len(take)]
            v0[take] = qvel0[next_job: next_job + len(take)]
            job[take] = np.arange(next_job, next_job + len(take))
            next_job += len(take)
            d, lane = self._chunk(self.mx, self.template, d, lane, jnp.asarray(reset),
                                  jnp.asarray(q0), jnp.asarray(v0))
            status = np.asarray(lane[2])
            done = np.flatnonzero((job >= 0) & (status != RUNNING))
            if len(done):
                ids = job[done]
                out.qpos[ids] = np.asarray(lane[3])[done]
                out.qvel[ids] = np.asarray(lane[4])[done]
                out.status[ids] = status[done]
                out.steps[ids] = np.asarray(lane[1])[done]
                out.rest_steps[ids] = np.asarray(lane[0])[done]
                job[done] = -1
                if progress is not None:
                    progress(len(done))
        self._d, self._lane = d, lane
        return out


@functools.lru_cache(maxsize=16)
def _compiled_chunk(n_upper: int, physics: PhysicsConfig):
    fn = functools.partial(_lane_chunk, n_upper=n_upper, physics=physics,
                           steps=physics.chunk_steps)
    return jax.jit(jax.vmap(fn, in_axes=(None, None, 0, 0, 0, 0, 0)), donate_argnums=(2, 3))

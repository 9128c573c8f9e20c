"""MJX backend: one lane is one tower stage; ``jax.vmap`` over lanes, ``lax.scan`` over time.

The compiled unit is a *chunk*: reset the lanes flagged for refill to their initial states,
then take ``chunk_steps`` physics steps with the status test (:func:`mjxstack.tower.step_status`)
after each. A lane's result is its state at the moment its stage was decided, captured inside
the loop, so it does not depend on the chunk length, the batch size or which other lanes share
the batch. Between chunks the host harvests decided lanes and refills them with waiting towers,
so a batch is never held by its slowest lane.

The runner is stateless: :meth:`MjxStageRunner.run` builds its :class:`Lanes` afresh and passes
them into and out of the compiled chunk (donated within the call), so an exception in the middle
of a run (a progress callback that raises, Ctrl-C) leaves nothing behind that a later run could
trip over. One ``jax.jit`` per scene structure (number of cubes, free base, chunk length); the
``mjx.Model`` and the status thresholds (:class:`mjxstack.tower.Limits`) are arguments, so the
physics numbers (friction, timestep, masses, settle speeds, time limit) are traced values and
changing them does not recompile. The batch size is a shape: each one compiles once.
"""

from __future__ import annotations

import functools
from typing import Any, NamedTuple

import numpy as np

from mjxstack import jaxsetup
from mjxstack.config import PhysicsConfig
from mjxstack.scene import build_model
from mjxstack.stage import StageResult
from mjxstack.tower import Limits, Status, step_status

jaxsetup.configure()

import contextlib  # noqa: E402
import io  # noqa: E402

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402

# mujoco.mjx prints a notice to stdout when its optional Warp backend is not installed.
with contextlib.redirect_stdout(io.StringIO()):
    from mujoco import mjx  # noqa: E402


class Lanes(NamedTuple):
    """The state of a batch of lanes between two chunks (leading axis: lane).

    ``data`` is the ``mjx.Data`` being stepped; ``anchor`` the pose when the current at-rest run
    began and ``counter`` its length in steps;
    ``steps`` the steps taken in the stage; ``status`` a :class:`Status` code; ``qpos``/``qvel``
    the state captured when the lane's stage was decided.
    """

    data: Any
    anchor: Any
    counter: Any
    steps: Any
    status: Any
    qpos: Any
    qvel: Any


def _lane_chunk(
    mx: Any,
    template: Any,
    lane: Lanes,
    reset: Any,
    qpos0: Any,
    qvel0: Any,
    limits: Limits,
    *,
    n_upper: int,
    free_base: bool,
    steps: int,
) -> Lanes:
    """One lane: optional reset, then ``steps`` physics steps with the status test.

    The physics keeps stepping after the stage is decided (a vmapped lane costs the same either
    way, and freezing the whole ``Data`` with a select per step measured 22% slower); the state
    at the moment of decision is captured in the lane's ``qpos``/``qvel`` instead.
    """
    fresh = template.replace(qpos=qpos0, qvel=qvel0)
    lane = Lanes(
        data=jax.tree.map(lambda a, b: jnp.where(reset, a, b), fresh, lane.data),
        anchor=jnp.where(reset, qpos0, lane.anchor),
        counter=jnp.where(reset, 0, lane.counter),
        steps=jnp.where(reset, 0, lane.steps),
        status=jnp.where(reset, Status.RUNNING, lane.status).astype(jnp.int8),
        qpos=lane.qpos,
        qvel=lane.qvel,
    )

    def body(lane: Lanes, _: None) -> tuple[Lanes, None]:
        d = mjx.step(mx, lane.data)
        was_running = lane.status == Status.RUNNING
        anchor, counter, nstep, status = step_status(
            jnp,
            d.qpos,
            d.qvel,
            lane.anchor,
            lane.counter,
            lane.steps,
            lane.status,
            n_upper,
            free_base,
            limits,
        )
        decided = was_running & (status != Status.RUNNING)
        return Lanes(
            d,
            anchor,
            counter,
            nstep,
            status,
            jnp.where(decided, d.qpos, lane.qpos),
            jnp.where(decided, d.qvel, lane.qvel),
        ), None

    lane, _ = jax.lax.scan(body, lane, None, length=steps)
    return lane


@functools.cache
def compiled_chunk(n_upper: int, free_base: bool, steps: int):
    """The jitted, vmapped chunk of one scene structure (shared by every physics)."""
    fn = functools.partial(_lane_chunk, n_upper=n_upper, free_base=free_base, steps=steps)
    return jax.jit(jax.vmap(fn, in_axes=(None, None, 0, 0, 0, 0, None)), donate_argnums=(2,))


class MjxStageRunner:
    """Runs stages of towers with ``n_upper`` cubes in MJX, ``batch`` lanes at a time.

    Holds only what does not change between runs (the model, the blank ``Data``, the limits).
    """

    def __init__(self, n_upper: int, physics: PhysicsConfig, batch: int = 1024) -> None:
        if batch < 1:
            msg = f"batch={batch!r}: expected an integer >= 1"
            raise ValueError(msg)
        self.n_upper, self.physics, self.batch = n_upper, physics, batch
        m = build_model(n_upper, physics)
        self.nq, self.nv = m.nq, m.nv
        self.mx = mjx.put_model(m)
        self.template = mjx.make_data(self.mx)
        self.limits = Limits(*(jnp.asarray(v) for v in Limits.of(physics)))
        self._chunk = compiled_chunk(n_upper, physics.free_base, physics.chunk_steps)

    def _fresh_lanes(self) -> Lanes:
        b = self.batch
        data = jax.tree.map(lambda x: jnp.broadcast_to(x, (b, *x.shape)).copy(), self.template)
        return Lanes(
            data,
            jnp.zeros((b, self.nq)),
            jnp.zeros(b, jnp.int32),
            jnp.zeros(b, jnp.int32),
            jnp.full(b, Status.IDLE, jnp.int8),
            jnp.zeros((b, self.nq)),
            jnp.zeros((b, self.nv)),
        )

    def run(self, qpos0: np.ndarray, qvel0: np.ndarray, progress=None) -> StageResult:
        n, batch = len(qpos0), self.batch
        out = StageResult(
            qpos=np.zeros((n, self.nq)),
            qvel=np.zeros((n, self.nv)),
            status=np.zeros(n, np.int8),
            steps=np.zeros(n, np.int32),
            rest_steps=np.zeros(n, np.int32),
        )
        job = np.full(batch, -1, np.int64)
        next_job = 0
        lanes = self._fresh_lanes()
        while True:
            free = np.flatnonzero(job < 0)
            take = free[: max(0, min(len(free), n - next_job))]
            if len(take) == 0 and not np.any(job >= 0):
                break
            reset = np.zeros(batch, bool)
            reset[take] = True
            q0 = np.zeros((batch, self.nq))
            v0 = np.zeros((batch, self.nv))
            q0[take] = qpos0[next_job : next_job + len(take)]
            v0[take] = qvel0[next_job : next_job + len(take)]
            job[take] = np.arange(next_job, next_job + len(take))
            next_job += len(take)
            lanes = self._chunk(
                self.mx,
                self.template,
                lanes,
                jnp.asarray(reset),
                jnp.asarray(q0),
                jnp.asarray(v0),
                self.limits,
            )
            status = np.asarray(lanes.status)
            done = np.flatnonzero((job >= 0) & (status != Status.RUNNING))
            if len(done):
                ids = job[done]
                out.qpos[ids] = np.asarray(lanes.qpos)[done]
                out.qvel[ids] = np.asarray(lanes.qvel)[done]
                out.status[ids] = status[done]
                out.steps[ids] = np.asarray(lanes.steps)[done]
                out.rest_steps[ids] = np.asarray(lanes.counter)[done]
                job[done] = -1
                if progress is not None:
                    progress(len(done))
        return out

"""Native backend: the same scene and lane logic on C MuJoCo through ``mujoco.rollout``.

Lanes are rolled out ``chunk_steps`` at a time on a persistent thread pool; after each chunk the
status test runs on every step of the returned trajectories (numpy, the same
:func:`mjxstack.tower.step_status` as MJX), decided lanes are removed, and the batch is topped
up from the waiting towers.  Chunk boundaries fall at multiples of ``chunk_steps`` of each lane's
own time, so results are independent of the batch size and thread count.

The constraint solver starts each step from the previous step's accelerations (its warm
start), which the state trajectory does not hold. With the semi-implicit Euler integrator a
step sets ``qvel += timestep * qacc``, so the last step's ``qacc`` is the difference of the
chunk's last two velocities over the timestep, and the next chunk starts from it: a lane
continues as in one uninterrupted rollout. (Restarting the solver cold at every chunk made a
resting cube drift by millimetres on MuJoCo 3.3, and left stacks vibrating.)
"""

from __future__ import annotations

import os

import mujoco
import numpy as np
from mujoco import rollout

from mjxstack.config import PhysicsConfig
from mjxstack.scene import build_model
from mjxstack.stage import StageResult
from mjxstack.tower import Limits, Status, step_status

#: The clock of every lane at the start of a chunk (s). Time is not part of the dynamics; a
#: clock far from 0 tells a lane that MuJoCo reset (to clock 0) from one that ran on.
CLOCK0 = 1000.0


class NativeStageRunner:
    """Runs stages of towers with ``n_upper`` cubes in C MuJoCo, ``batch`` lanes at a time."""

    def __init__(
        self, n_upper: int, physics: PhysicsConfig, batch: int = 1024, threads: int | None = None
    ) -> None:
        if batch < 1:
            msg = f"batch={batch!r}: expected an integer >= 1"
            raise ValueError(msg)
        self.n_upper, self.physics, self.batch = n_upper, physics, batch
        self.model = build_model(n_upper, physics)
        self.nq, self.nv = self.model.nq, self.model.nv
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        self.nstate = mujoco.mj_stateSize(self.model, spec)
        if self.nstate != 1 + self.nq + self.nv:
            msg = f"unexpected native state size {self.nstate} for nq={self.nq}, nv={self.nv}"
            raise RuntimeError(msg)
        nthread = threads or len(os.sched_getaffinity(0))
        self.datas = [mujoco.MjData(self.model) for _ in range(max(1, nthread))]

    def run(
        self, qpos0: np.ndarray, qvel0: np.ndarray, progress=None, record: bool = False
    ) -> StageResult:
        """Every lane until its stage is decided; ``record`` keeps each lane's path (qpos at
        release and after every step, as :class:`StageResult.paths`) for rendering."""
        n, nq, nv = len(qpos0), self.nq, self.nv
        paths: list[list[np.ndarray]] | None = (
            [[np.asarray(qpos0[j], dtype=np.float64)[None]] for j in range(n)] if record else None
        )
        p, k = self.physics, self.physics.chunk_steps
        limits = Limits.of(p)
        out = StageResult(
            qpos=np.zeros((n, nq)),
            qvel=np.zeros((n, nv)),
            status=np.zeros(n, np.int8),
            steps=np.zeros(n, np.int32),
            rest_steps=np.zeros(n, np.int32),
        )
        ids = np.zeros(0, np.int64)
        state = np.zeros((0, self.nstate))
        warm = np.zeros((0, nv))
        anchor = np.zeros((0, nq))
        counter = np.zeros(0, np.int32)
        steps = np.zeros(0, np.int32)
        next_job = 0
        while next_job < n or len(ids):
            take = min(self.batch - len(ids), n - next_job)
            if take > 0:
                new = np.zeros((take, self.nstate))
                new[:, 1 : 1 + nq] = qpos0[next_job : next_job + take]
                new[:, 1 + nq :] = qvel0[next_job : next_job + take]
                ids = np.concatenate([ids, np.arange(next_job, next_job + take)])
                state = np.concatenate([state, new])
                warm = np.concatenate([warm, np.zeros((take, nv))])
                anchor = np.concatenate([anchor, new[:, 1 : 1 + nq]])
                counter = np.concatenate([counter, np.zeros(take, np.int32)])
                steps = np.concatenate([steps, np.zeros(take, np.int32)])
                next_job += take
            # Every lane's clock starts the chunk at CLOCK0. When the physics blows up, MuJoCo
            # warns, resets the lane to the model's initial state (clock 0) and goes on with
            # finite numbers; a lane whose clock is off its course was reset, and its state is
            # made non-finite, as MJX leaves it, so that it is never scored as standing.
            state[:, 0] = CLOCK0
            traj, _ = rollout.rollout(
                self.model,
                self.datas,
                state,
                nstep=k,
                initial_warmstart=warm,
                persistent_pool=True,
            )
            status = np.full(len(ids), Status.RUNNING, np.int8)
            expected = CLOCK0 + p.timestep * np.arange(1, k + 1)
            reset = np.maximum.accumulate(
                np.abs(traj[:, :, 0] - expected) > 0.5 * p.timestep, axis=1
            )
            if reset.any():
                traj = traj.copy()
                traj[:, :, 1:][reset] = np.nan
            final = traj[:, -1].copy()
            if p.integrator == "euler":  # the last step's qacc: the next chunk's warm start
                before = traj[:, -2, 1 + nq :] if k > 1 else state[:, 1 + nq :]
                with np.errstate(invalid="ignore"):
                    warm = (traj[:, -1, 1 + nq :] - before) / p.timestep
            last = np.full(len(ids), k - 1)
            for t in range(k):
                was_running = status == Status.RUNNING
                s = traj[:, t]
                anchor, counter, steps, status = step_status(
                    np,
                    s[:, 1 : 1 + nq],
                    s[:, 1 + nq :],
                    anchor,
                    counter,
                    steps,
                    status,
                    self.n_upper,
                    p.free_base,
                    limits,
                )
                decided = was_running & (status != Status.RUNNING)
                final[decided] = s[decided]
                last[decided] = t
            if paths is not None:
                for j, lane in enumerate(ids):
                    paths[lane].append(traj[j, : last[j] + 1, 1 : 1 + nq])
            done = status != Status.RUNNING
            if np.any(done):
                d_ids = ids[done]
                out.qpos[d_ids] = final[done, 1 : 1 + nq]
                out.qvel[d_ids] = final[done, 1 + nq :]
                out.status[d_ids] = status[done]
                out.steps[d_ids] = steps[done]
                out.rest_steps[d_ids] = counter[done]
                if progress is not None:
                    progress(int(done.sum()))
            keep = ~done
            ids, counter, steps = ids[keep], counter[keep], steps[keep]
            anchor, warm = anchor[keep], warm[keep]
            state = final[keep]
        if paths is not None:
            out.paths = [np.concatenate(p) for p in paths]
        return out

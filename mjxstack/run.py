"""A data-set job: sample (or read) parameters, simulate them part by part, write the parts.

The work is split into parts of ``part_size`` consecutive sample indices.  Parts already on
disk are skipped (resume); missing parts are shared among worker processes, one per core by
default, each a single-device JAX process pinned to its core: the measured fastest and the only
deadlock-free way to use both cores of a CPU with MJX (see :mod:`mjxstack.jaxsetup`).  A worker
that reports nothing for ``stall_s`` seconds is killed and its unfinished parts are restarted.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import queue
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from mjxstack.cluster import connect, run_on_ray
from mjxstack.config import PhysicsConfig
from mjxstack.dataset import DatasetWriter, read_dataset, read_manifest
from mjxstack.errors import ConfigError, SimError
from mjxstack.experiments import experiment as make_experiment
from mjxstack.mujoco_log import warnings_to
from mjxstack.params import check_params, params_sha256, read_params
from mjxstack.part import PartWork, compute_part
from mjxstack.simulate import BACKENDS
from mjxstack.tower import Status

#: Where the parts of a job run: this machine's worker processes, or Ray tasks.
CLUSTERS = ("local", "ray")

#: The data set's log of native MuJoCo's warnings.
LOG_NAME = "mujoco.log"

#: Rows per written part, unless a job says otherwise.
PART_SIZE = 4096

#: The most towers one data set holds: 10^8 is 9 days of MJX on this CPU and ~25 GB of Parquet.
MAX_ROWS = 100_000_000

#: The most lanes simulated together: an MJX lane of a 3-cube tower holds about 5 kB, so
#: 65,536 lanes are about 350 MB (a million lanes were 5.3 GB); the fastest measured is 256-4096.
MAX_BATCH = 65_536


@dataclass(frozen=True, eq=False)
class Job:
    """Everything a data-set command asked for.

    The towers are sampled (``experiment``, ``n``, ``seed``, ``cubes``, ``dists``) or given:
    as a file (``params_file``, see :func:`mjxstack.read_params`) or in memory (``params``,
    (n, N, 3) metres, with row labels ``labels``).
    """

    out: str
    experiment: str = "e1"
    n: int | None = 1000
    seed: int = 0
    cubes: int | None = None
    dists: tuple[str, ...] = ()
    params_file: str | None = None
    params: np.ndarray | None = None
    labels: np.ndarray | None = None
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    backend: str = "mjx"
    batch: int = 256
    part_size: int = PART_SIZE
    fmt: str = "parquet"
    workers: int = 0
    force: bool = False
    stall_s: float = 900.0
    cluster: str = "local"

    def validate(self) -> None:
        if self.backend not in BACKENDS:
            msg = f"unknown backend {self.backend!r}; known: {list(BACKENDS)}"
            raise ConfigError(msg)
        if self.params_file is not None and self.params is not None:
            msg = "give the towers as a params file or as an array, not both"
            raise ConfigError(msg)
        if (
            self.params_file is None
            and self.params is None
            and (self.n is None or not 1 <= self.n <= MAX_ROWS)
        ):
            msg = (
                f"--n={self.n!r}: expected an integer in [1, {MAX_ROWS:,}] (split larger runs "
                "into data sets of several seeds)"
            )
            raise ConfigError(msg)
        if not 1 <= self.batch <= MAX_BATCH:
            msg = f"--batch={self.batch!r}: expected an integer in [1, {MAX_BATCH:,}]"
            raise ConfigError(msg)
        if self.part_size < 1:
            msg = f"--part-size={self.part_size!r}: expected an integer >= 1"
            raise ConfigError(msg)
        if self.cluster not in CLUSTERS:
            msg = f"--cluster={self.cluster!r}: expected one of {list(CLUSTERS)}"
            raise ConfigError(msg)
        if self.workers < 0:
            msg = f"--workers={self.workers!r}: expected 0 (one per core) or a positive integer"
            raise ConfigError(msg)
        if not 0 <= self.seed < 2**64:  # numpy's seeds are 64-bit: larger ones would alias
            msg = f"--seed={self.seed!r}: expected an integer in [0, 2^64)"
            raise ConfigError(msg)


@dataclass
class Plan:
    """The resolved work of a job: how to get the parameters of any index range."""

    job: Job
    n: int
    n_cubes: int
    identity: dict[str, Any]
    params: np.ndarray | None = None  # from a params file
    labels: np.ndarray | None = None

    def parameters(self, start: int, stop: int) -> tuple[np.ndarray, np.ndarray]:
        """The offsets and ``sample`` labels of the rows ``[start, stop)``."""
        if self.params is not None:
            return self.params[start:stop], self.labels[start:stop]
        exp = make_experiment(self.job.experiment, self.job.cubes, list(self.job.dists))
        return exp.sample(self.job.seed, start, stop), np.arange(start, stop, dtype=np.int64)

    def work(self, start: int, stop: int) -> PartWork:
        """The rows ``[start, stop)`` as work to simulate anywhere (they travel with it)."""
        params, labels = self.parameters(start, stop)
        job = self.job
        return PartWork(params, labels, job.physics, job.backend, job.batch)


def plan(job: Job) -> Plan:
    """Validate a job and resolve its parameters and data-set identity."""
    job.validate()
    identity: dict[str, Any] = {
        "physics": job.physics.to_dict(),
        "backend": job.backend,
        "part_size": job.part_size,
        "format": job.fmt,
    }
    if job.params_file is not None or job.params is not None:
        if job.params_file is not None:
            params, labels = read_params(job.params_file, job.cubes)
        else:
            params, labels = check_params(job.params, job.labels)
        identity.update(
            {
                "experiment": "params",
                "params_sha256": params_sha256(params, labels),
                "n": len(params),
                "cubes": params.shape[1],
            }
        )
        return Plan(job, len(params), params.shape[1], identity, params, labels)
    exp = make_experiment(job.experiment, job.cubes, list(job.dists))
    identity.update(
        {
            "experiment": exp.name,
            "n": job.n,
            "seed": job.seed,
            "cubes": exp.n_cubes,
            "distributions": exp.describe(),
        }
    )
    return Plan(job, int(job.n), exp.n_cubes, identity)


def simulate_part(
    pl: Plan, writer: DatasetWriter, p: int, progress: Callable[[int, int], None] | None = None
) -> dict[str, float]:
    """Simulate part ``p`` and write it; returns its env-steps and wall time."""
    frame, stats = compute_part(pl.work(*writer.part_range(p)), progress)
    writer.write_part(p, frame)
    return stats


def _die_with_parent(parent: int) -> None:
    """Have the kernel kill this worker when its parent dies (``kill -9`` included), so no
    orphan writes parts after the run that held the data set's lock is gone (Linux; elsewhere
    the worker checks its parent between parts)."""
    try:
        import ctypes
        import signal

        libc = ctypes.CDLL(None, use_errno=True)
        pr_set_pdeathsig = 1
        libc.prctl(pr_set_pdeathsig, int(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent:  # the parent died before the request took effect
        os._exit(1)


def _worker(job: Job, tasks: Any, cpu: int | None, q: Any, wid: int, parent: int) -> None:
    """Worker process: take parts from ``tasks`` until it is empty, reporting through ``q``."""
    try:
        _die_with_parent(parent)
        if cpu is not None:
            os.sched_setaffinity(0, {cpu})
        pl = plan(job)
        # the parent holds the data set's lock for the whole run
        writer = DatasetWriter(Path(job.out), pl.identity, force=False, lock=False)
        with warnings_to(writer.out / LOG_NAME):
            _take_parts(pl, writer, tasks, q, wid, parent)
        q.put(("done", wid))
    except BaseException as exc:  # reported to the parent, which prints one line
        q.put(("error", wid, f"{type(exc).__name__}: {exc}"))


def _take_parts(pl: Plan, writer: DatasetWriter, tasks: Any, q: Any, wid: int, parent: int):
    """Simulate and write parts from ``tasks`` until it is empty."""
    while True:
        try:
            p = tasks.get_nowait()
        except queue.Empty:
            return
        if os.getppid() != parent:
            os._exit(1)
        q.put(("start", wid, p))
        stats = simulate_part(pl, writer, p, progress=lambda d, t: q.put(("progress", wid, d, t)))
        q.put(("part", wid, p, stats))


def prepare(job: Job) -> tuple[Plan, DatasetWriter]:
    """Validate a job and open (or resume) its data set; raises before any work is done."""
    pl = plan(job)
    if job.cluster == "ray":  # an unreachable cluster is an error before anything is written
        connect()
    return pl, DatasetWriter(Path(job.out), pl.identity, force=job.force)


def execute(
    pl: Plan,
    writer: DatasetWriter,
    progress: Callable[[int, int], None] | None = None,
    log: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Simulate the missing parts of a prepared job and finalize its data set.

    The writer's lock is released when this returns or raises. Native MuJoCo's warnings go
    to ``OUT/mujoco.log`` (:mod:`mjxstack.mujoco_log`).
    """
    with writer, warnings_to(writer.out / LOG_NAME):
        return _execute(pl, writer, progress, log)


def _execute(
    pl: Plan,
    writer: DatasetWriter,
    progress: Callable[[int, int], None] | None,
    log: Callable[[str], None] | None,
) -> dict[str, Any]:
    job = pl.job
    todo = writer.missing_parts()
    t0 = time.perf_counter()
    stats: list[dict[str, float]] = []
    skipped = len(range(0, pl.n, job.part_size)) - len(todo)
    if skipped and todo and log:
        log(f"resuming: {skipped} part(s) already on disk, {len(todo)} to simulate")
    cpus = sorted(os.sched_getaffinity(0))
    # never more processes than parts: an idle worker still starts (and compiles)
    workers = min(job.workers or len(cpus), max(1, len(todo)))
    if job.backend == "native":
        workers = 1  # mujoco.rollout is multi-threaded already
    if log and job.cluster == "local" and job.backend == "mjx" and todo and not skipped:
        hint = balance_hint(pl.n, job.part_size, job.workers or len(cpus))
        if hint:
            log(hint)
    if todo:
        if job.cluster == "ray":
            stats = run_on_ray(pl, writer, todo, progress, log)
            workers = len(todo)
        elif workers <= 1:
            for p in todo:
                stats.append(simulate_part(pl, writer, p, progress))
        else:
            stats = _run_parallel(job, todo, workers, cpus, progress, log)
    wall = time.perf_counter() - t0
    previous = {}
    if writer.complete:
        previous = read_manifest(job.out)
    else:
        steps = sum(s["env_steps"] for s in stats)
        writer.finalize(
            wall_s=round(wall, 3),
            env_steps=steps,
            workers=workers,
            batch=job.batch,
            cluster=job.cluster,
        )
    frame = read_dataset(job.out)
    return summarize(
        frame,
        pl.n_cubes,
        wall=wall,
        env_steps=sum(s["env_steps"] for s in stats),
        simulated_rows=sum(writer.part_range(p)[1] - writer.part_range(p)[0] for p in todo),
        previous=previous,
    )


def even_part_size(n: int, part_size: int, workers: int) -> int:
    """A part size near ``part_size`` whose parts share out evenly over ``workers``.

    A part runs on one worker from start to end, so with 3 parts on 2 workers the last one
    runs alone (12,000 E2 towers: 119 s with parts of 4096 rows against 96 s with parts of
    6000, measured in one run). ``part_size`` is returned unchanged when its parts already
    share out evenly, when there are so many parts per worker that the last round hardly
    matters, or when there are fewer parts than workers. Those all start at once, and a
    single part runs in the calling process, which keeps its traced models for the next data
    set; splitting one measured slower (the README's first command: 85.5 s with its 4,000-row
    sets in two parts against 68.5 s in one).
    """
    parts = -(-n // part_size)
    if workers < 2 or parts < workers or parts % workers == 0 or parts >= 4 * workers:
        return part_size
    # The largest size whose part count is a multiple of the workers (rounding can leave
    # ceil(n / ceil(n / k)) parts below k, so step down until it divides).
    size = -(-n // (parts // workers * workers))
    while size > 1 and (-(-n // size)) % workers:
        size -= 1
    return size if (-(-n // size)) % workers == 0 else part_size


def balance_hint(n: int, part_size: int, workers: int) -> str | None:
    """A one-line hint when the parts of a job do not share out evenly over the workers."""
    better = even_part_size(n, part_size, workers)
    if better == part_size:
        return None
    parts = -(-n // part_size)
    idle = -(-parts // workers) * workers - parts
    return (
        f"{parts} part(s) of up to {part_size} rows for {workers} workers leave {idle} worker(s) "
        f"idle in the last round; --part-size {better} gives each worker the same share"
    )


def _run_parallel(
    job: Job,
    todo: list[int],
    workers: int,
    cpus: list[int],
    progress: Callable[[int, int], None] | None,
    log: Callable[[str], None] | None,
) -> list[dict[str, float]]:
    """Share the parts among worker processes (a part goes to whichever worker is free)."""
    ctx = mp.get_context("spawn")
    q, tasks = ctx.Queue(), ctx.Queue()
    for p in todo:
        tasks.put(p)
    procs: dict[int, Any] = {}
    last_seen: dict[int, float] = {}
    in_flight: dict[int, int | None] = {}
    restarts = dict.fromkeys(range(workers), 0)
    stats: list[dict[str, float]] = []

    def start(w: int) -> None:
        proc = ctx.Process(
            target=_worker,
            args=(job, tasks, cpus[w % len(cpus)], q, w, os.getpid()),
            daemon=True,
        )
        proc.start()
        procs[w], last_seen[w], in_flight[w] = proc, time.monotonic(), None

    for w in range(workers):
        start(w)
    running = set(procs)
    try:
        while running:
            try:
                msg = q.get(timeout=5.0)
            except queue.Empty:
                msg = None
            now = time.monotonic()
            if msg is not None:
                kind, w = msg[0], msg[1]
                last_seen[w] = now
                if kind == "start":
                    in_flight[w] = msg[2]
                elif kind == "progress" and progress is not None:
                    progress(msg[2], msg[3])
                elif kind == "part":
                    in_flight[w] = None
                    stats.append(msg[3])
                elif kind == "done":
                    running.discard(w)
                elif kind == "error":
                    text = f"worker {w} failed: {msg[2]}"
                    raise SimError(text)
            for w in list(running):
                dead = not procs[w].is_alive() and now - last_seen[w] > 10.0
                if now - last_seen[w] > job.stall_s or dead:
                    procs[w].kill()
                    procs[w].join()
                    if restarts[w] >= 2:
                        text = f"worker {w} stalled {restarts[w] + 1} times; giving up"
                        raise SimError(text)
                    restarts[w] += 1
                    if log:
                        log(
                            f"worker {w} made no progress for {now - last_seen[w]:.0f} s; "
                            "restarting it"
                        )
                    if in_flight[w] is not None:
                        tasks.put(in_flight[w])
                    start(w)
    finally:
        for proc in procs.values():
            if proc.is_alive():
                proc.kill()
                proc.join()
    return stats


def summarize(
    frame: pd.DataFrame,
    n_cubes: int,
    *,
    wall: float,
    env_steps: float,
    simulated_rows: int,
    previous: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Counts, success rates per stage, failures by stage, diagnostics and throughput."""
    n = len(frame)
    stages = []
    failed_total = 0
    reached = n
    for i in range(1, n_cubes + 1):
        top = frame[f"onTop_{i}"]
        ok = int((top == 1).sum())
        unknown = int(top.isna().sum())
        failed_here = (
            max(0, reached - ok - unknown)
            if i == 1
            else int(((frame[f"onTop_{i - 1}"] == 1) & (top == 0)).sum())
        )
        stages.append(
            {
                "stage": i,
                "reached": int(reached),
                "success": ok,
                "success_rate": ok / n if n else float("nan"),
                "conditional_success_rate": ok / reached if reached else float("nan"),
                "failed_here": failed_here,
                "unsettled": int(frame[f"unsettled_{i}"].sum()),
                "nonfinite": int(frame[f"nonfinite_{i}"].sum()),
                "interpenetrating": int(
                    (frame[f"status_{i}"] == Status.INTERPENETRATING.label).sum()
                ),
            }
        )
        failed_total += failed_here
        reached = ok
    for s in stages:
        s["share_of_failures"] = s["failed_here"] / failed_total if failed_total else 0.0
    out = {
        "rows": n,
        "cubes": n_cubes,
        "stages": stages,
        "failure_rate": 1 - stages[-1]["success"] / n if n else float("nan"),
        "simulated_rows": simulated_rows,
        "wall_s": wall,
        "env_steps": env_steps,
        "rollouts_per_s": simulated_rows / wall if wall > 0 and simulated_rows else None,
        "env_steps_per_s": env_steps / wall if wall > 0 and simulated_rows else None,
    }
    if previous:
        out["previous_run"] = {k: previous.get(k) for k in ("finished", "wall_s", "env_steps")}
    return out

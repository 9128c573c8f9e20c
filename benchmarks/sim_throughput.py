"""Simulator throughput: MJX against native MuJoCo on the same E1 stacks and E2 towers.

Reports, in one run, compile time (first call) separately from steady-state throughput
(rollouts/s = towers/s, env-steps/s = physics steps of active lanes per second) and prints the
MJX/native ratio. One process here (one core for MJX, both for native); the rollout command
runs one MJX process per core: ``--cli`` times the whole command on both backends for both
experiments and prints that ratio too.

    python benchmarks/sim_throughput.py                     # E1 8192 stacks, E2 4096 towers
    taskset -c 0 python benchmarks/sim_throughput.py        # per core (per CPU-second too)
    python benchmarks/sim_throughput.py --cli --e1-n 40000 --e2-n 12000  # + the rollout command
    taskset -c 0 python benchmarks/sim_throughput.py --heights 3,4,5,10 --e2-n 1024  # by height
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from mjxstack.config import PhysicsConfig
from mjxstack.experiments import experiment
from mjxstack.simulate import runner, simulate


def steps_of(frame, n_cubes, physics):
    return float(
        sum(np.nansum(frame[f"stageTime_{i}"]) for i in range(1, n_cubes + 1)) / physics.timestep
    )


def measure(name, n, backend, batch, physics, cubes=None):
    exp = experiment(name, cubes)
    params = exp.sample(123, 0, n)
    t0 = time.perf_counter()
    for k in range(1, exp.n_cubes + 1):  # compile (or load) every stage model first
        runner(backend, k, physics, batch)
        warm = params[:1].copy()
        simulate(warm, physics, backend=backend, batch=batch) if k == 1 else None
    if exp.n_cubes > 1:
        simulate(params[: min(n, 2 * batch)], physics, backend=backend, batch=batch)
    compile_s = time.perf_counter() - t0
    t0, c0 = time.perf_counter(), time.process_time()
    frame = simulate(params, physics, backend=backend, batch=batch)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    steps = steps_of(frame, exp.n_cubes, physics)
    return {
        "experiment": name,
        "cubes": exp.n_cubes,
        "backend": backend,
        "n": n,
        "batch": batch,
        "compile_or_warmup_s": round(compile_s, 2),
        "wall_s": round(wall, 2),
        "rollouts_per_s": round(n / wall, 1),
        "env_steps_per_s": round(steps / wall),
        "cpu_s": round(cpu, 2),
        "rollouts_per_cpu_s": round(n / cpu, 1),
        "mean_steps_per_tower": round(steps / n, 1),
        "success": float((frame[f"onTop_{exp.n_cubes}"] == 1).mean()),
    }


def cli_run(name, n, backend, workers):
    """Wall time of the whole rollout command (interpreter start, imports, cache loads and
    worker start included: what a user waits for)."""
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        cmd = [
            sys.executable,
            "-m",
            "mjxstack.rollout",
            "--experiment",
            name,
            "--n",
            str(n),
            "--seed",
            "1",
            "--backend",
            backend,
            "--out",
            f"{tmp}/{name}",
            "--json",
            "--workers",
            str(workers),
        ]
        out = subprocess.run(cmd, capture_output=True, text=True, check=True)
        wall = time.perf_counter() - t0
        summary = json.loads(out.stdout[out.stdout.index("{") :])
    return {
        "command": " ".join(cmd[1:]).replace(tmp, "TMP"),
        "experiment": name,
        "backend": backend,
        "wall_s_including_start": round(wall, 1),
        "rollouts_per_s": round(n / wall, 1),
        "env_steps_per_s": round(summary["env_steps"] / wall),
    }


def by_height(args, physics) -> list[dict]:
    """Compile (or cache load) and CPU time per tower for each height and backend."""
    try:
        heights = [int(h) for h in args.heights.split(",") if h.strip()]
    except ValueError:
        raise SystemExit(
            f"--heights={args.heights!r}: expected whole numbers, e.g. 3,4,5"
        ) from None
    backends = [b for b in args.backends.split(",") if b.strip()]
    if not backends or not set(backends) <= {"native", "mjx"}:
        raise SystemExit(f"--backends={args.backends!r}: expected native, mjx or both")
    rows = []
    for h in heights:
        for backend in backends:
            r = measure("e2", args.e2_n, backend, args.batch, physics, cubes=h)
            r["ms_cpu_per_tower"] = round(1000 * r["cpu_s"] / r["n"], 2)
            rows.append(r)
            print(json.dumps(r), flush=True)
    print(f"cpus: {len(os.sched_getaffinity(0))}")
    return rows


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--e1-n", type=int, default=8192)
    ap.add_argument("--e2-n", type=int, default=4096)
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--cli", action="store_true", help="also time the rollout command")
    ap.add_argument("--workers", type=int, default=0)
    ap.add_argument(
        "--heights",
        default=None,
        help="E2 towers of these heights only (e.g. 3,4,5,10; --e2-n each): compile and time "
        "per tower on both backends",
    )
    ap.add_argument("--backends", default="native,mjx", help="with --heights: which backends")
    args = ap.parse_args(argv)
    physics = PhysicsConfig()
    if args.heights:
        by_height(args, physics)
        return
    rows = []
    for name, n in (("e1", args.e1_n), ("e2", args.e2_n)):
        for backend in ("native", "mjx"):
            r = measure(name, n, backend, args.batch, physics)
            rows.append(r)
            print(json.dumps(r), flush=True)
        mjx_, nat = rows[-1], rows[-2]
        print(
            f"{name}: MJX/native throughput ratio "
            f"{mjx_['rollouts_per_s'] / nat['rollouts_per_s']:.3f} (per CPU-second "
            f"{mjx_['rollouts_per_cpu_s'] / nat['rollouts_per_cpu_s']:.3f})",
            flush=True,
        )
    if args.cli:
        for name, n in (("e1", args.e1_n), ("e2", args.e2_n)):
            walls = {}
            for backend in ("native", "mjx"):
                r = cli_run(name, n, backend, args.workers)
                walls[backend] = r["wall_s_including_start"]
                print(json.dumps(r), flush=True)
            print(
                f"{name}, whole rollout command: MJX/native {walls['native'] / walls['mjx']:.3f}",
                flush=True,
            )
    print(f"cpus: {len(os.sched_getaffinity(0))}")


if __name__ == "__main__":
    main()

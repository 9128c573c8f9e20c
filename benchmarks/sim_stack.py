"""Choosing the simulator stack (JAX / MuJoCo / MJX versions) by measurement.

Each candidate stack is a virtual environment with this project installed (``pip install -e
. --no-deps`` beside the stack's own jax, jaxlib, mujoco and mujoco-mjx). For every one, in
turns so that a drifting machine hits each alike, the script measures:

* ``inprocess``: in-process MJX speed on one core (``taskset``), batch 256: ``mjxstack.simulate``
  on E1 stacks and E2 towers after a warm-up call that compiles or loads every stage model;
  towers/s and env-steps/s (physics steps of lanes still deciding their stage);
* ``hang``: a script that runs its own JAX computation before its first MJX simulation
  (``jnp.ones(3)``, JAX imported before ``mjxstack``), with every core allowed, under a time
  limit: ``ok`` or ``hung``;
* ``cli``: the whole ``python -m mjxstack.rollout`` command (interpreter start, imports, cache
  loads included; compile cache warmed first) on MJX and on native MuJoCo, E1 and E2, and
  their ratio;
* ``fidelity``: onTop agreement of MJX (default physics) with native MuJoCo's reference
  (1 ms, default solver) on the same E1 drops and E2 towers (``benchmarks/sim_fidelity.py``).

    python benchmarks/sim_stack.py --stack pin=.venv --stack jax062=/path/venv ... \\
        --rounds 2 --json benchmarks/results/sim_stack.json
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

INPROCESS = r"""
import json, sys, time
import numpy as np
from mjxstack.config import PhysicsConfig
from mjxstack.experiments import experiment
from mjxstack.simulate import simulate

name, n, batch = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
overrides = json.loads(sys.argv[4])
physics = PhysicsConfig(**overrides)
exp = experiment(name)
params = exp.sample(123, 0, n)
t0 = time.perf_counter()
simulate(params[: min(n, 2 * batch)], physics, backend="mjx", batch=batch)
warm = time.perf_counter() - t0
t0, c0 = time.perf_counter(), time.process_time()
frame = simulate(params, physics, backend="mjx", batch=batch)
wall, cpu = time.perf_counter() - t0, time.process_time() - c0
steps = sum(np.nansum(frame[f"stageTime_{i}"]) for i in range(1, exp.n_cubes + 1))
steps /= physics.timestep
print(json.dumps({"experiment": name, "n": n, "towers_per_s": round(n / wall, 1),
                  "env_steps_per_s": round(steps / wall), "warm_up_s": round(warm, 1),
                  "towers_per_cpu_s": round(n / cpu, 1), "env_steps_per_cpu_s": round(steps / cpu),
                  "success": float((frame[f"onTop_{exp.n_cubes}"] == 1).mean())}))
"""

HANG = r"""
import sys
if sys.argv[1] == "jax-first":
    import jax, jax.numpy as jnp
    jnp.ones(3).block_until_ready()
    import mjxstack
else:
    import mjxstack
    import jax, jax.numpy as jnp
    jnp.ones(3).block_until_ready()
from mjxstack.experiments import experiment
params = experiment("e2").sample(5, 0, 256)
frame = mjxstack.simulate(params, mjxstack.PhysicsConfig(), backend="mjx", batch=256)
print("ok", int((frame["onTop_3"] == 1).sum()))
"""


def python_of(venv: str) -> str:
    return str(Path(venv) / "bin" / "python")


def versions(py: str) -> dict[str, str]:
    code = (
        "import json; from importlib import metadata as m; print(json.dumps({n: m.version(n) "
        "for n in ('jax', 'jaxlib', 'mujoco', 'mujoco-mjx', 'numpy')}))"
    )
    out = subprocess.run([py, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def inprocess(py: str, name: str, n: int, batch: int, physics: dict) -> dict:
    """One core: the warm-up call compiles or loads every stage model, then ``n`` towers."""
    cmd = ["taskset", "-c", "0", py, "-c", INPROCESS, name, str(n), str(batch), json.dumps(physics)]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=3600, cwd=ROOT)
    if out.returncode:
        return {"error": out.stderr.strip().splitlines()[-1:]}
    return json.loads(out.stdout.strip().splitlines()[-1])


def hang(py: str, limit: float, tries: int) -> dict:
    """A JAX computation of the script's own before its first MJX simulation (JAX imported
    before and after ``mjxstack``), every core allowed: ``ok`` or ``hung`` per try."""
    res: dict[str, list] = {}
    for order in ("jax-first", "mjxstack-first"):
        for _ in range(tries):
            t0 = time.perf_counter()
            try:
                out = subprocess.run(
                    [py, "-c", HANG, order], capture_output=True, text=True, timeout=limit, cwd=ROOT
                )
            except subprocess.TimeoutExpired:
                res.setdefault(order, []).append(f"hung (> {limit:.0f} s)")
                continue
            wall = time.perf_counter() - t0
            if out.returncode:
                res.setdefault(order, []).append(f"error: {out.stderr.strip().splitlines()[-1:]}")
            else:
                res.setdefault(order, []).append(f"ok ({wall:.0f} s)")
    return res


def rollout(py: str, experiment: str, n: int, backend: str, out: str) -> float:
    cmd = [
        py, "-m", "mjxstack.rollout", "--experiment", experiment, "--n", str(n), "--seed", "1",
        "--backend", backend, "--out", out, "--json",
    ]  # fmt: skip
    t0 = time.perf_counter()
    subprocess.run(cmd, capture_output=True, text=True, check=True, cwd=ROOT, timeout=3600)
    return round(time.perf_counter() - t0, 1)


def cli(py: str, e1_n: int, e2_n: int) -> dict:
    res = {}
    with tempfile.TemporaryDirectory() as tmp:
        for exp in ("e1", "e2"):  # warm the compile cache of each stage model
            rollout(py, exp, 300, "mjx", f"{tmp}/warm-{exp}")
        for exp, n in (("e1", e1_n), ("e2", e2_n)):
            walls = {b: rollout(py, exp, n, b, f"{tmp}/{exp}-{b}") for b in ("native", "mjx")}
            res[exp] = {
                "n": n,
                "native_s": walls["native"],
                "mjx_s": walls["mjx"],
                "mjx_over_native": round(walls["native"] / walls["mjx"], 3),
            }
    return res


def fidelity(py: str, e1_n: int, e2_n: int, cache: str, physics: str) -> dict:
    spec = ",".join(f"{k}={v}" for k, v in json.loads(physics).items())
    cmd = [
        py, str(ROOT / "benchmarks" / "sim_fidelity.py"), "--n", str(e1_n), "--towers",
        str(e2_n), "--cache", cache, "--json", "--physics", spec,
    ]  # fmt: skip
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=7200)
    if out.returncode:
        return {"error": out.stderr.strip().splitlines()[-3:]}
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stack", action="append", required=True, help="NAME=VENV; repeatable")
    ap.add_argument("--rounds", type=int, default=2, help="turns of the speed measurements")
    ap.add_argument("--measure", default="inprocess,hang,cli,fidelity")
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--physics", default="{}", help="JSON of PhysicsConfig overrides")
    ap.add_argument("--ip-e1", type=int, default=4096, help="in-process E1 stacks")
    ap.add_argument("--ip-e2", type=int, default=2048, help="in-process E2 towers")
    ap.add_argument("--e1-n", type=int, default=40000)
    ap.add_argument("--e2-n", type=int, default=12000)
    ap.add_argument("--fid-e1", type=int, default=4000)
    ap.add_argument("--fid-e2", type=int, default=4000)
    ap.add_argument("--hang-limit", type=float, default=300.0)
    ap.add_argument("--hang-tries", type=int, default=2)
    ap.add_argument("--cache", default="data/sim-fidelity", help="reference simulations")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    stacks = dict(s.split("=", 1) for s in args.stack)
    todo = set(args.measure.split(","))
    report: dict = {"cpus": len(os.sched_getaffinity(0)), "stacks": {}}
    for name, venv in stacks.items():
        report["stacks"][name] = {"venv": venv, "versions": versions(python_of(venv))}

    def emit(name: str, key: str, value: object) -> None:
        entry = report["stacks"][name]
        if key in ("inprocess", "cli"):
            entry.setdefault(key, []).append(value)
        else:
            entry[key] = value
        print(json.dumps({"stack": name, key: value}), flush=True)
        if args.json:
            args.json.write_text(json.dumps(report, indent=2) + "\n")

    for name, venv in stacks.items():
        if "hang" in todo:
            emit(name, "hang", hang(python_of(venv), args.hang_limit, args.hang_tries))
    for _ in range(args.rounds):
        for name, venv in stacks.items():
            if "inprocess" in todo:
                phys = json.loads(args.physics)
                emit(
                    name,
                    "inprocess",
                    {
                        exp: inprocess(python_of(venv), exp, n, args.batch, phys)
                        for exp, n in (("e1", args.ip_e1), ("e2", args.ip_e2))
                    },
                )
        for name, venv in stacks.items():
            if "cli" in todo:
                emit(name, "cli", cli(python_of(venv), args.e1_n, args.e2_n))
    for name, venv in stacks.items():
        if "fidelity" in todo:
            emit(
                name,
                "fidelity",
                fidelity(python_of(venv), args.fid_e1, args.fid_e2, args.cache, args.physics),
            )
    if args.json:
        print(f"wrote {args.json}", file=sys.stderr)


if __name__ == "__main__":
    main()

"""Physics fidelity: onTop agreement of the default settings with a high-fidelity reference.

The reference is native MuJoCo at 1 ms with its default solver (Newton, 100 iterations, 50
line-search iterations), pyramidal cone, condim 3, 3 s per stage, same scene and friction.
Compared: MJX and native with the default settings (5 ms, Newton 4/4), or with other settings
(``--physics timestep=0.004,iterations=6``), on the same E1 drops and E2 towers.

    python benchmarks/sim_fidelity.py --n 4000 --towers 4000 --cache data/sim-fidelity --json

Reported per experiment: agreement on the last onTop (``onTop_3`` for towers) and on every
onTop, the success rates of the reference and of each candidate, the towers each candidate
left without an outcome (``<NA>``) and the stages that reached the time limit. ``--cache``
keeps the reference simulations (Parquet, named by the MuJoCo version, seed and size), which
are the slow part.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import time
from importlib import metadata
from pathlib import Path

import pandas as pd

from mjxstack import scene, tower
from mjxstack.config import PhysicsConfig, reference_physics
from mjxstack.experiments import experiment
from mjxstack.simulate import simulate

SEED = 2024


def parse_physics(text: str) -> dict[str, object]:
    out: dict[str, object] = {}
    for item in filter(None, (t.strip() for t in text.split(","))):
        key, _, value = item.partition("=")
        kind = type(getattr(PhysicsConfig(), key))
        out[key] = value.lower() in ("1", "true") if kind is bool else kind(value)
    return out


def agreement(a: pd.DataFrame, b: pd.DataFrame, cols: list[str]) -> float:
    both = a[cols].notna().all(axis=1) & b[cols].notna().all(axis=1)
    same = (a.loc[both, cols].astype(int) == b.loc[both, cols].astype(int)).all(axis=1)
    return float(same.sum() / len(a))


def summary(frame: pd.DataFrame, n_cubes: int) -> dict[str, object]:
    last = frame[f"onTop_{n_cubes}"]
    return {
        "success": float((last == 1).mean()),
        "na": int(last.isna().sum()),
        "timeouts": int(sum(frame[f"unsettled_{i}"].sum() for i in range(1, n_cubes + 1))),
    }


def reference(name: str, n: int, friction: float, cache: Path | None) -> pd.DataFrame:
    exp = experiment(name)
    ref_cfg = reference_physics().replace(friction=friction)
    path = None
    if cache is not None:
        code = hashlib.sha256(
            b"".join(Path(m.__file__).read_bytes() for m in (scene, tower))
        ).hexdigest()[:8]  # the scene and the stage rule the reference was simulated with
        # one reference for every stack compared: the first MuJoCo that made it is kept
        tag = f"{name}-n{n}-s{SEED}-f{friction}-{code}"
        path = cache / f"reference-{tag}.parquet"
        if path.is_file():
            return pd.read_parquet(path)
    frame = simulate(exp.sample(SEED, 0, n), ref_cfg, backend="native", batch=1024)
    frame["reference_mujoco"] = metadata.version("mujoco")
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        frame.to_parquet(path)
    return frame


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000, help="E1 drops")
    ap.add_argument("--towers", type=int, default=0, help="also compare this many E2 towers")
    ap.add_argument("--friction", type=float, default=0.6)
    ap.add_argument("--physics", default="", help="candidate settings, e.g. timestep=0.004")
    ap.add_argument("--backends", default="native,mjx")
    ap.add_argument("--cache", type=Path, help="folder keeping the reference simulations")
    ap.add_argument("--json", action="store_true", help="print one JSON line at the end")
    args = ap.parse_args()
    candidate = PhysicsConfig(friction=args.friction).replace(**parse_physics(args.physics))
    report: dict[str, object] = {
        "mujoco": metadata.version("mujoco"),
        "jax": metadata.version("jax"),
        "mujoco-mjx": metadata.version("mujoco-mjx"),
        "physics": args.physics or "default",
    }
    for name, n in (("e1", args.n), ("e2", args.towers)):
        if n <= 0:
            continue
        exp = experiment(name)
        k = exp.n_cubes
        cols = [f"onTop_{i}" for i in range(1, k + 1)]
        ref = reference(name, n, args.friction, args.cache)
        row: dict[str, object] = {
            "n": n,
            "reference": {**summary(ref, k), "mujoco": str(ref["reference_mujoco"].iloc[0])},
        }
        for backend in args.backends.split(","):
            t0 = time.perf_counter()
            got = simulate(exp.sample(SEED, 0, n), candidate, backend=backend, batch=256)
            row[backend] = {
                **summary(got, k),
                "agree_last": agreement(got, ref, [f"onTop_{k}"]),
                "agree_all": agreement(got, ref, cols),
                "wall_s": round(time.perf_counter() - t0, 1),
            }
        report[name] = row
        if not args.json:
            print(json.dumps({name: row}), flush=True)
    if args.json:
        print(json.dumps(report), flush=True)


if __name__ == "__main__":
    main()

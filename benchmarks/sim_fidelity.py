"""Physics fidelity: onTop agreement of the default settings with a high-fidelity reference.

The reference is native MuJoCo at 1 ms with its default solver (Newton, 100 iterations, 50
line-search iterations), pyramidal cone, condim 3, 3 s per stage, same scene and friction.
Compared: MJX and native with the default settings (5 ms, Newton 4/4), on the same E1 drops
(and optionally E2 towers).

    python benchmarks/sim_fidelity.py --n 1000
"""

from __future__ import annotations

import argparse
import json

from mjxstack.config import PhysicsConfig, reference_physics
from mjxstack.experiments import experiment
from mjxstack.simulate import simulate


def agreement(a, b, n_cubes):
    cols = [f"onTop_{i}" for i in range(1, n_cubes + 1)]
    return float((a[cols].astype(int) == b[cols].astype(int)).all(axis=1).mean())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--towers", type=int, default=0, help="also compare this many E2 towers")
    ap.add_argument("--friction", type=float, default=0.6)
    args = ap.parse_args()
    default = PhysicsConfig(friction=args.friction)
    ref_cfg = reference_physics().replace(friction=args.friction)
    for name, n in (("e1", args.n), ("e2", args.towers)):
        if n <= 0:
            continue
        exp = experiment(name)
        params = exp.sample(2024, 0, n)
        ref = simulate(params, ref_cfg, backend="native", batch=1024)
        row = {
            "experiment": name,
            "n": n,
            "friction": args.friction,
            "reference_success": float((ref[f"onTop_{exp.n_cubes}"] == 1).mean()),
        }
        for backend in ("native", "mjx"):
            got = simulate(params, default, backend=backend, batch=1024)
            row[f"{backend}_default_agreement"] = agreement(got, ref, exp.n_cubes)
            row[f"{backend}_default_success"] = float((got[f"onTop_{exp.n_cubes}"] == 1).mean())
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()

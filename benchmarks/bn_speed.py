"""Speed of the bn package against R bnlearn 5.2.1 (quoted) and pgmpy / causal-learn (measured).

    .venv/bin/python benchmarks/bn_speed.py            # full run (~1-3 min without peers)
    .venv/bin/python benchmarks/bn_speed.py --quick    # smaller synthetic data
    .venv/bin/python benchmarks/bn_speed.py --no-peers # skip pgmpy / causal-learn

Sections: (1) pc.stable x2 on the bnlearn reference data, checked against bnlearn's arcs
and test count; (2) PC-stable on a synthetic data set sampled from a 12-node network,
100k..800k rows, for linearity and memory; (3) logic sampling throughput on that
network; (4) the same PC task in pgmpy and causal-learn when installed. Times are
best-of-k wall clock after one warm-up run (steady state); the first run is reported
separately. bnlearn times are quoted from runs of R bnlearn 5.2.1 on this machine kind
(benchmarks/README.md).
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import bn  # noqa: E402

REF = ROOT.parent / "shared" / "reference" / "bnlearn"
BNLEARN_SECONDS = {"learning.test": 0.017, "asia": 0.022, "alarm": 0.97}


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def timed(fn, repeat: int):
    t0 = time.perf_counter()
    out = fn()
    first = time.perf_counter() - t0
    best = first
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return out, first, best


def network_12(seed: int = 2024) -> bn.DiscreteBN:
    """A fixed random 12-node network: 2-5 levels, up to 3 parents, Dirichlet(1) CPTs."""
    rng = np.random.default_rng(seed)
    names = [f"X{i}" for i in range(12)]
    levels = {n: [f"s{k}" for k in range(int(rng.integers(2, 6)))] for n in names}
    parents, cpts = {}, {}
    for i, n in enumerate(names):
        k = int(rng.integers(1, min(i, 3) + 1)) if i else 0
        ps = sorted(rng.choice(i, size=k, replace=False).tolist()) if k else []
        parents[n] = tuple(names[j] for j in ps)
        shape = [len(levels[p]) for p in parents[n]] + [len(levels[n])]
        flat = rng.dirichlet(np.full(shape[-1], 0.5), size=int(np.prod(shape[:-1])))
        cpts[n] = flat.reshape(shape)
    return bn.DiscreteBN(parents, levels, cpts)


def section_reference(repeat: int) -> dict:
    print("== pc_stable (x2, alpha 0.05) on bnlearn's data sets")
    print(
        f"{'data':14s} {'rows x cols':>12s} {'first s':>8s} {'best s':>8s} {'bnlearn s':>9s} "
        f"{'speed-up':>8s} {'ntests':>7s} {'same as bnlearn':>15s}"
    )
    out = {}
    for name in ("learning.test", "asia", "alarm"):
        if not (REF / f"{name}.codes.csv.gz").exists():
            print(f"{name}: reference files absent, skipped")
            continue
        levels = json.loads((REF / f"{name}.levels.json").read_text())
        data = bn.read_csv(REF / f"{name}.codes.csv.gz", levels, codes=True)
        ref = json.loads((REF / f"{name}.pc-stable-x2-a0.05.json").read_text())
        res, first, best = timed(lambda data=data: bn.pc_stable(data), repeat)
        same = (
            set(res.cpdag.edges) == {tuple(a) for a in ref["arcs"]} and res.ntests == ref["ntests"]
        )
        ratio = BNLEARN_SECONDS[name] / best
        print(
            f"{name:14s} {data.n_rows:>6d} x {data.n_cols:<3d} {first:8.3f} {best:8.3f} "
            f"{BNLEARN_SECONDS[name]:9.3f} {ratio:7.1f}x {res.ntests:7d} {str(same):>15s}"
        )
        out[name] = {
            "first_s": first,
            "best_s": best,
            "ntests": res.ntests,
            "same": same,
            "data": data,
        }
    return out


def section_scaling(model: bn.DiscreteBN, rows: list[int], repeat: int) -> None:
    print("\n== pc_stable on data sampled from a 12-node network (linearity, memory)")
    t0 = time.perf_counter()
    full = bn.sample(model, max(rows), np.random.default_rng(1))
    print(f"sampled {full.n_rows} x {full.n_cols} in {time.perf_counter() - t0:.2f} s")
    print(
        f"{'rows':>8s} {'best s':>8s} {'us/row':>7s} {'ntests':>7s} {'ns/(row*test)':>13s} "
        f"{'arcs':>5s} {'peak RSS MB':>11s}"
    )
    for n in rows:
        data = full.head(n)
        res, _, best = timed(lambda data=data: bn.pc_stable(data), repeat)
        print(
            f"{n:8d} {best:8.3f} {best / n * 1e6:7.3f} {res.ntests:7d} "
            f"{best / (n * res.ntests_run) * 1e9:13.2f} {res.cpdag.number_of_edges():5d} "
            f"{peak_rss_mb():11.0f}"
        )


def section_sampling(model: bn.DiscreteBN, n: int) -> None:
    print("\n== logic sampling on the 12-node network (all 12 nodes sampled)")
    sinks = [v for v in model.nodes if not model.children(v)]
    root = model.nodes[0]
    event = dict.fromkeys(sinks, 0)
    evidence = {root: 1}
    rng = np.random.default_rng(3)
    bn.logic_sampling(model, event, evidence, n=200_000, rng=rng)
    el = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        res = bn.logic_sampling(model, event, evidence, n=n, rng=rng)
        el = min(el, time.perf_counter() - t0)
    exact = bn.exact_query(model, event, evidence)
    print(
        f"{n} samples in {el:.3f} s (best of 3) = {n / el / 1e6:.1f} M samples/s; p = {res.p:.5f} "
        f"(exact {exact:.5f}), accepted {res.n_accepted}"
    )


def section_peers(ours: dict) -> None:
    print("\n== peers on the same data (one run each)")
    # pgmpy emits a deprecation warning per CI test; they would drown the table.
    warnings.simplefilter("ignore")
    for name in ("asia", "alarm"):
        if name not in ours:
            continue
        data = ours[name]["data"]
        frame = data.to_frame()
        mine = bn.pc_stable(data)
        our_skel = {frozenset(e) for e in mine.skeleton.edges}
        try:
            from pgmpy.estimators import PC

            t0 = time.perf_counter()
            est = PC(frame).estimate(
                variant="stable",
                ci_test="chi_square",
                significance_level=0.05,
                return_type="pdag",
                show_progress=False,
            )
            el = time.perf_counter() - t0
            skel = {frozenset(e) for e in est.edges()}
            print(
                f"pgmpy PC stable     {name:6s} {el:8.3f} s  ratio to ours "
                f"{el / ours[name]['best_s']:6.1f}x  same skeleton: {skel == our_skel}"
            )
        except ImportError:
            print("pgmpy not installed: skipped")
        except Exception as exc:  # a peer's API change must not stop the benchmark
            print(f"pgmpy failed: {type(exc).__name__}: {exc}")
        try:
            from causallearn.search.ConstraintBased.PC import pc

            arr = np.column_stack([data.column(v) for v in data.names]).astype(np.int64)
            t0 = time.perf_counter()
            cg = pc(arr, alpha=0.05, indep_test="chisq", stable=True, show_progress=False)
            el = time.perf_counter() - t0
            g = cg.G.graph
            skel = {
                frozenset((data.names[i], data.names[j]))
                for i in range(len(data.names))
                for j in range(i + 1, len(data.names))
                if g[i, j] != 0 or g[j, i] != 0
            }
            print(
                f"causal-learn PC     {name:6s} {el:8.3f} s  ratio to ours "
                f"{el / ours[name]['best_s']:6.1f}x  same skeleton: {skel == our_skel}"
            )
        except ImportError:
            print("causal-learn not installed: skipped")
        except Exception as exc:  # a peer's API change must not stop the benchmark
            print(f"causal-learn failed: {type(exc).__name__}: {exc}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="synthetic data up to 200k rows")
    ap.add_argument("--no-peers", action="store_true", help="skip pgmpy and causal-learn")
    ap.add_argument("--repeat", type=int, default=5, help="timed runs after the warm-up")
    args = ap.parse_args()
    print(f"python {sys.version.split()[0]}, numpy {np.__version__}")
    ours = section_reference(args.repeat)
    model = network_12()
    rows = [50_000, 100_000, 200_000] if args.quick else [100_000, 200_000, 400_000, 800_000]
    section_scaling(model, rows, max(1, args.repeat // 2))
    section_sampling(model, 5_000_000)
    if not args.no_peers:
        section_peers(ours)


if __name__ == "__main__":
    main()

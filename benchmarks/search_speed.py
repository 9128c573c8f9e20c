"""Speed of the search package: lookup tables, the paper's per-state search, CLI start-up.

Run from the repository root:

    python benchmarks/search_speed.py [--quick] [--json OUT.json]

Models are learned from synthetic stacking data (tests/search/synth.py: no simulator needed)
with the paper's interval counts, plus a dense hand-made E2 model (onTop_3 depends on every
x/y offset) as the worst case for the vectorised inference. Timings are wall-clock on this
machine; first call (cold: imports, einsum path) and steady state (median of repeats) are
reported separately, and ratios are taken against baselines measured in the same run.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run as a script: the repository root (and its tests) importable

import numpy as np  # noqa: E402

import bn  # noqa: E402
from search.core.goal import Goal  # noqa: E402
from search.paper.bfs import closest_success  # noqa: E402
from search.paper.config import LearnConfig  # noqa: E402
from search.paper.learning import learn  # noqa: E402
from search.paper.model import CorrectionModel  # noqa: E402
from search.paper.table.build import build_table  # noqa: E402
from tests.search.synth import stack_frame  # noqa: E402


def timed(fn, repeat: int):
    t0 = time.perf_counter()
    out = fn()
    first = time.perf_counter() - t0
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return out, first, statistics.median(times) if times else first


def dense_e2(base: CorrectionModel, seed: int = 0) -> CorrectionModel:
    """The learned E2 model with onTop_2, onTop_3 depending on every earlier x/y offset."""
    rng = np.random.default_rng(seed)
    net = base.network
    parents = {n: tuple(net.parents(n)) for n in net.nodes}
    xy = [f"{k}_{i}" for i in (1, 2, 3) for k in ("xOff", "yOff")]
    parents["onTop_2"] = (*xy[:4], "dropOff_2", "onTop_1")
    parents["onTop_3"] = (*xy, "dropOff_3", "onTop_2")
    levels = {n: net.levels(n) for n in net.nodes}
    cpts = {n: np.asarray(net.cpt(n)) for n in net.nodes}
    for n in ("onTop_2", "onTop_3"):
        shape = tuple(len(levels[p]) for p in parents[n]) + (2,)
        cpts[n] = rng.dirichlet([0.5, 0.5], size=shape[:-1]).reshape(shape)
    dense = bn.DiscreteBN(parents, levels, cpts)
    return CorrectionModel(dense, base.discretizer, base.treatments, Goal("onTop_3"))


def table_bench(name: str, model: CorrectionModel, repeat: int) -> dict:
    def build():
        model._grids.clear()  # measure inference too, not the cached grid
        return build_table(model, epsilon=0.8)

    tab, first, steady = timed(build, repeat)
    return {"model": name, "states": tab.n_states, "first_s": first, "steady_s": steady}


def per_state_exact(model: CorrectionModel, k: int, rng) -> dict:
    """Algorithm 1 state by state (exact p lookup): queries per state, time per state."""
    p = model.success_grid()
    shape = p.shape
    starts = [tuple(int(rng.integers(n)) for n in shape) for _ in range(k)]
    t0 = time.perf_counter()
    queries = [closest_success(lambda s: p[s], shape, s0, 0.8).n_queries for s0 in starts]
    dt = time.perf_counter() - t0
    return {
        "states": k,
        "seconds": dt,
        "mean_queries": float(np.mean(queries)),
        "median_queries": float(np.median(queries)),
        "max_queries": int(np.max(queries)),
    }


def paper_way(model: CorrectionModel, n_states: int, n_samples: int, rng) -> dict:
    """BFS whose every probability query is a logic-sampling run (bn.logic_sampling), as the
    paper did with bnlearn; a query with no accepted sample counts as p = 0, as cpquery's."""
    goal = {model.goal.variable: model.goal.levels[0]}
    shape = model.space.shape
    calls = {"n": 0, "rejected": 0}

    def p_of(state):
        calls["n"] += 1
        try:
            return bn.logic_sampling(
                model.network, goal, evidence=model.assignment(state), n=n_samples, rng=rng
            ).p
        except bn.InferenceError:
            calls["rejected"] += 1
            return 0.0

    starts = [tuple(int(rng.integers(n)) for n in shape) for _ in range(n_states)]
    t0 = time.perf_counter()
    for s0 in starts:
        closest_success(p_of, shape, s0, 0.8)
    dt = time.perf_counter() - t0
    return {
        "states": n_states,
        "n_samples": n_samples,
        "queries": calls["n"],
        "queries_without_accepted_sample": calls["rejected"],
        "seconds": dt,
        "seconds_per_query": dt / calls["n"],
    }


def cli_bench(args: list[str], repeat: int) -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = subprocess.run(
            [sys.executable, "-m", "search.cli", *args],
            env=env,
            cwd=ROOT,
            capture_output=True,
            text=True,
            check=False,
        )
        times.append(time.perf_counter() - t0)
        if r.returncode != 0:
            msg = f"stackfix {' '.join(args)} failed: {r.stderr}"
            raise RuntimeError(msg)
    return {"median_s": statistics.median(times), "min_s": min(times), "max_s": max(times)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer rows and repeats (smoke run)")
    ap.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    opts = ap.parse_args()
    rng = np.random.default_rng(0)
    repeat = 2 if opts.quick else 5
    out: dict = {"python": sys.version.split()[0], "numpy": np.__version__, "cpus": os.cpu_count()}

    t0 = time.perf_counter()
    e1_rows = 10_000 if opts.quick else 40_000
    e1, _ = learn(stack_frame(e1_rows, 1, np.random.default_rng(1)), LearnConfig("e1"))
    e2, rep2 = learn(
        stack_frame(50_000 if opts.quick else 200_000, 3, np.random.default_rng(2)),
        LearnConfig("e2"),
    )
    out["learn_s"] = time.perf_counter() - t0
    out["e2_arcs"] = len(rep2.arcs)
    e2d = dense_e2(e2)

    out["tables"] = [
        table_bench("e1", e1, repeat),
        table_bench("e2 learned", e2, repeat),
        table_bench("e2 dense", e2d, repeat),
    ]
    for row in out["tables"]:
        print(
            f"table {row['model']:<11} {row['states']:>7} states: first {row['first_s']:.3f} s, "
            f"steady {row['steady_s']:.3f} s"
        )

    ps = per_state_exact(e2d, 200 if opts.quick else 2000, rng)
    ps["extrapolated_all_states_s"] = ps["seconds"] / ps["states"] * e2d.space.size
    out["per_state_exact_bfs"] = ps
    print(
        f"per-state BFS (exact lookups), {ps['states']} states: {ps['seconds']:.2f} s, "
        f"mean {ps['mean_queries']:.0f} queries/state -> all states "
        f"~{ps['extrapolated_all_states_s']:.0f} s"
    )

    ls = paper_way(e2d, 2 if opts.quick else 3, 50_000, rng)
    est = ps["mean_queries"] * e2d.space.size * ls["seconds_per_query"]
    ls["extrapolated_all_states_h"] = est / 3600
    ls["ratio_vs_table"] = est / out["tables"][2]["steady_s"]
    # A state's evidence has probability ~1/151,875 (quantile intervals): ~100 accepted
    # samples per query need ~100/P(state) forward samples; sampling cost is linear in n.
    p_state = 1.0
    for t in e2d.treatments:
        p_state *= float(np.mean(e2d.network.cpt(t)))
    n_100 = 100 / p_state
    ls["n_for_100_accepted"] = n_100
    ls["extrapolated_100_accepted_h"] = est * n_100 / ls["n_samples"] / 3600
    out["paper_way_logic_sampling"] = ls
    print(
        f"paper's way (BFS + logic sampling, n={ls['n_samples']}/query): "
        f"{ls['seconds_per_query'] * 1e3:.1f} ms/query, "
        f"{ls['queries_without_accepted_sample']}/{ls['queries']} queries had no accepted sample; "
        f"all states ~{ls['extrapolated_all_states_h']:.1f} h = {ls['ratio_vs_table']:.0f}x the "
        "table build; "
        f"with ~100 accepted samples per query (n ~{n_100:.2g}) "
        f"~{ls['extrapolated_100_accepted_h']:.0f} h"
    )

    tmp = ROOT / "benchmarks" / "results"
    tmp.mkdir(parents=True, exist_ok=True)
    model_path, table_path = tmp / ".bench_e2_model.json", tmp / ".bench_e2_table.json"
    e2d.save(model_path)
    build_table(e2d, epsilon=0.8).save(table_path)
    action = [
        "xOff_1=0.02",
        "yOff_1=0",
        "dropOff_1=0.01",
        "xOff_2=0.01",
        "yOff_2=0",
        "dropOff_2=0.01",
        "xOff_3=0",
        "yOff_3=0",
        "dropOff_3=0.01",
    ]
    reps = 5 if opts.quick else 15
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    t0 = time.perf_counter()
    for _ in range(reps):
        subprocess.run([sys.executable, "-c", "pass"], env=env, check=True)
    bare = (time.perf_counter() - t0) / reps
    out["cli"] = {
        "python_start_s": bare,
        "correct_table_json": cli_bench(["correct", str(table_path), *action, "--json"], reps),
        "correct_table_text": cli_bench(["correct", str(table_path), *action], reps),
        "correct_model_json": cli_bench(
            ["correct", str(model_path), *action, "--json"], max(3, reps // 3)
        ),
    }
    for k, v in out["cli"].items():
        if isinstance(v, dict):
            print(
                f"stackfix {k:<20} median {v['median_s']:.3f} s (min {v['min_s']:.3f}, max "
                f"{v['max_s']:.3f})"
            )
    print(f"python -c pass: {bare:.3f} s")
    model_path.unlink()
    table_path.unlink()
    if opts.json:
        opts.json.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()

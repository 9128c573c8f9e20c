"""Speed of large lookup tables through the Python API (``search.LookupTable``).

A three-cube model with 10 equal-width intervals for every x/y offset and 3 for every drop
(27,000,000 treatment states, latent balance causes) is learned from synthetic towers
(tests/search/synth.py: no simulator needed), then:

* build: exact p and support of every state and the multi-source BFS (``search.build_table``);
* save as binary, open (memory-mapped; header checked) and verify (whole-file SHA-256);
* one query (``LookupTable.lookup``) and a CSV of 40,000 actions (read, ``correct_frame``,
  ``write_csv``), with a plain-Python reference loop timed in the same run for scale. Queries
  are timed on a freshly opened table (``query_us``: 20,000 random actions, most of them the
  first to read their block, whose checksum is then verified) and again over the same actions
  (``query_warm_us``: every block read before, only the ranges of the values checked).

    python benchmarks/table_speed.py [--intervals 10] [--json OUT.json]
    git show REV:search/table.py > /tmp/table_rev.py
    python benchmarks/table_speed.py --against /tmp/table_rev.py   # paired with another version

``--against FILE`` also opens the same file with the ``LookupTable`` of another version of
``search/table.py`` and times both in turn on the same actions (1,000 queries each, the order
alternating), cold and warm: ``paired_us``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run as a script: the repository root (and its tests) importable

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from search.core.frames import correct_frame, write_csv  # noqa: E402
from search.paper.config import LearnConfig  # noqa: E402
from search.paper.learning import learn  # noqa: E402
from search.paper.table.build import build_table  # noqa: E402
from search.paper.table.memory import LookupTable  # noqa: E402
from tests.search.synth import stack_frame  # noqa: E402


def _median(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def paired(path: Path, rows: list[dict], other: Path) -> dict:
    """Per-query microseconds of this version and ``other``, freshly opened on ``path``, in
    turn on the same rows: cold (each block's first read), then warm (the same rows again)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("table_other", other)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    tables = {"this": LookupTable.open(path), "other": module.LookupTable.open(path)}
    for table in tables.values():
        table.lookup(rows[0])
    out = {}
    for phase in ("cold", "warm"):
        total = dict.fromkeys(tables, 0.0)
        for r in range(0, len(rows), 1000):
            order = list(tables) if (r // 1000) % 2 == 0 else list(tables)[::-1]
            for name in order:
                t0 = time.perf_counter()
                for values in rows[r : r + 1000]:
                    tables[name].lookup(values)
                total[name] += time.perf_counter() - t0
        out[phase] = {name: t / len(rows) * 1e6 for name, t in total.items()}
    return out


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--intervals", type=int, default=10, help="x/y intervals of every cube")
    ap.add_argument("--rows", type=int, default=200_000, help="synthetic training towers")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--against", type=Path, default=None, help="another search/table.py")
    args = ap.parse_args(argv)
    k = args.intervals
    frame = stack_frame(args.rows, 3, np.random.default_rng(0))
    frame["sample"] = np.arange(len(frame))
    intervals = {
        f"{kind}_{i}": (3 if kind == "dropOff" else k)
        for i in (1, 2, 3)
        for kind in ("xOff", "yOff", "dropOff")
    }
    t0 = time.perf_counter()
    config = LearnConfig(
        "e2", intervals, discretization="interval", stage_aware=True, balance=True, max_sx=2
    )
    model, _ = learn(frame, config)
    out = {"states": model.space.size, "learn_s": time.perf_counter() - t0}
    t0 = time.perf_counter()
    table = build_table(model.with_options(target=0.9))
    out["build_s"] = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "table"
        t0 = time.perf_counter()
        table.save(path, "binary")
        out["save_s"] = time.perf_counter() - t0
        out["file_mb"] = path.stat().st_size / 2**20
        out["open_s"] = _median(lambda: LookupTable.open(path), 7)
        opened = LookupTable.open(path)
        out["verify_s"] = _median(opened.verify, 3)
        opened = LookupTable.open(path)  # unverified: each block is checked on its first read
        rng = np.random.default_rng(1)
        n = 40_000
        actions = pd.DataFrame(
            {
                t: rng.uniform(0.005, 0.1, n)
                if t.startswith("dropOff")
                else rng.uniform(-0.03, 0.03, n)
                for t in model.space.names
            }
        )
        actions["sample"] = np.arange(n)
        rows = actions.drop(columns="sample").to_dict("records")
        opened.lookup(rows[0])
        reps = 20_000
        t0 = time.perf_counter()
        for i in range(reps):
            opened.lookup(rows[i % n])
        out["query_us"] = (time.perf_counter() - t0) / reps * 1e6
        t0 = time.perf_counter()
        for i in range(reps):
            opened.lookup(rows[i % n])
        out["query_warm_us"] = (time.perf_counter() - t0) / reps * 1e6
        t0 = time.perf_counter()
        for _ in range(reps):
            sum(j * j for j in range(40))
        out["reference_loop_us"] = (time.perf_counter() - t0) / reps * 1e6
        if args.against is not None:
            out["paired_us"] = paired(path, rows[:reps], args.against)
        src, dst = Path(tmp) / "actions.csv", Path(tmp) / "corrected.csv"
        actions.to_csv(src, index=False)

        def batch():
            write_csv(correct_frame(opened, pd.read_csv(src)), dst)

        out["csv_40k_s"] = _median(batch, 5)
    for key, value in out.items():
        if isinstance(value, dict):
            text = json.dumps(value)
        else:
            text = f"{value:,.4g}" if isinstance(value, float) else f"{value:,}"
        print(f"{key:>18}: {text}")
    if args.json:
        args.json.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    main()

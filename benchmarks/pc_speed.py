"""PC-stable (x2, alpha 0.05): ours against R bnlearn 5.2.1, side by side on the same data.

    .venv/bin/python benchmarks/pc_speed.py                 # both networks, bnlearn if found
    .venv/bin/python benchmarks/pc_speed.py --repeat 3 --json out.json
    .venv/bin/python benchmarks/pc_speed.py --busy 0,1,2     # ours beside 0, 1, 2 busy cores

Two networks of the usual benchmark shapes, sampled with a fixed seed:

* ALARM: the true DAG of ``tests/bn/data/alarm.modelstring.txt``, CPTs fitted by ``bn.fit``
  (BDeu, iss 10) on bnlearn's 20,000 alarm rows; 100,000 rows drawn (seed 7).
* INSURANCE: the true DAG with CPTs fitted (iss 1) on bnlearn's 20,000 insurance rows,
  stored in ``benchmarks/networks/insurance.json``; 50,000 rows drawn (seed 11).

For each: our time (the first call in the process, which loads the compiled kernels, then the
best and median of ``--repeat`` calls; both cores, then one), bnlearn's (``Rscript``, best
and median of ``--repeat``, same data written as CSV) when an R with bnlearn is found
(``BNLEARN_LIB`` names its library), whether both learned the same arcs with the same test
count, the time per test, and the bound set by memory traffic: every joint table counted reads
its columns once (one byte per value), at the read bandwidth measured here on an array far
larger than the caches.

``--busy 0,1,2`` times ours alone (no bnlearn) with that many other processes spinning (a busy
core each), three ways in turn, best and median of ``--repeat``: as it runs (the thread count
adapted to the free cores, :mod:`bn.cores`), on one thread, and on every thread always (the
kernels' split over every core whatever the load). The goal: as it runs, never slower than one
thread by more than the share of the machine it gets; one thread timed beside the same load
already runs at that share, so the ratio of the two medians should not exceed 1.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import bn  # noqa: E402
from bn.citest import CountingTest  # noqa: E402

REF = ROOT / "tests" / "bn" / "data"
NETWORKS = ROOT / "benchmarks" / "networks"

R_SCRIPT = r"""
lib <- Sys.getenv("BNLEARN_LIB")
suppressMessages(if (nzchar(lib)) library(bnlearn, lib.loc = lib) else library(bnlearn))
args <- commandArgs(TRUE)
codes <- read.csv(args[1])
cards <- read.csv(args[2])
d <- codes
for (i in seq_len(nrow(cards)))
  d[[cards$name[i]]] <- factor(codes[[cards$name[i]]], levels = 0:(cards$levels[i] - 1))
times <- c()
for (k in seq_len(as.integer(args[3]))) {
  t <- system.time(r <- suppressWarnings(pc.stable(d, test = "x2", alpha = 0.05)))
  times <- c(times, t[["elapsed"]])
}
a <- arcs(r)
cat(sprintf("%s\n", as.character(packageVersion("bnlearn"))))
cat(sprintf("%.4f %.4f %d\n", min(times), median(times), ntests(r)))
for (i in seq_len(nrow(a))) cat(a[i, 1], a[i, 2], "\n")
"""


def alarm_network() -> bn.DiscreteBN:
    levels = json.loads((REF / "alarm.levels.json").read_text())
    data = bn.read_csv(REF / "alarm.codes.csv.gz", levels, codes=True)
    dag = bn.parse_modelstring((REF / "alarm.modelstring.txt").read_text())
    return bn.fit(dag, data, iss=10)


def insurance_network() -> bn.DiscreteBN:
    return bn.load(NETWORKS / "insurance.json")


CASES = {
    "ALARM": (alarm_network, 100_000, 7),
    "INSURANCE": (insurance_network, 50_000, 11),
}


def read_bandwidth() -> float:
    """Bytes per second for reading a 1 GiB array once (far beyond every cache)."""
    a = np.ones(2**27, dtype=np.uint64)
    a.sum()
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        a.sum()
        best = min(best, time.perf_counter() - t0)
    return a.nbytes / best


class Spy(CountingTest):
    """Counts the bytes the joint tables read (one byte per value of each column)."""

    bytes_read = 0

    def _count(self, keys):
        Spy.bytes_read += sum(len(k) for k in keys) * self.n
        return super()._count(keys)


def ours(data: bn.DiscreteData, repeat: int) -> dict:
    import numba

    from bn import pc as pcmod

    t0 = time.perf_counter()
    res = bn.pc_stable(data)
    first = time.perf_counter() - t0
    out = {"first_s": first, "ntests": res.ntests, "ntests_run": res.ntests_run}
    for threads in (numba.config.NUMBA_NUM_THREADS, 1):
        numba.set_num_threads(threads)
        times = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            res = bn.pc_stable(data)
            times.append(time.perf_counter() - t0)
        out[f"best_s_{threads}_threads"] = min(times)
        out[f"median_s_{threads}_threads"] = float(np.median(times))
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    out["threads"] = numba.config.NUMBA_NUM_THREADS
    out["best_s"] = out[f"best_s_{out['threads']}_threads"]
    out["median_s"] = out[f"median_s_{out['threads']}_threads"]
    original = pcmod.CountingTest
    pcmod.CountingTest = Spy
    try:
        Spy.bytes_read = 0
        bn.pc_stable(data)
    finally:
        pcmod.CountingTest = original
    out["bytes_read"] = Spy.bytes_read
    out["arcs"] = sorted(res.cpdag.edges)
    return out


def bnlearn(data: bn.DiscreteData, repeat: int, work: Path) -> dict | None:
    rscript = shutil.which("Rscript")
    if rscript is None:
        return None
    import pandas as pd

    csv = work / "data.csv"
    pd.DataFrame({n: data.column(n) for n in data.names}).to_csv(csv, index=False)
    cards = work / "cards.csv"
    cards.write_text("name,levels\n" + "".join(f"{n},{data.n_levels(n)}\n" for n in data.names))
    script = work / "pc.R"
    script.write_text(R_SCRIPT)
    run = subprocess.run(
        [rscript, str(script), str(csv), str(cards), str(repeat)],
        capture_output=True,
        text=True,
        check=False,
    )
    if run.returncode != 0:
        print(f"  bnlearn not run: {run.stderr.strip().splitlines()[-1:]}")
        return None
    lines = run.stdout.strip().splitlines()
    best, median, ntests = lines[1].split()
    arcs = sorted(tuple(line.split()) for line in lines[2:])
    return {
        "version": lines[0],
        "best_s": float(best),
        "median_s": float(median),
        "ntests": int(ntests),
        "arcs": arcs,
    }


def _timed(data: bn.DiscreteData, repeat: int) -> tuple[float, float]:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        bn.pc_stable(data)
        times.append(time.perf_counter() - t0)
    return min(times), float(np.median(times))


def under_load(datasets: dict, busy_counts: list[int], repeat: int) -> dict:
    """Ours as it runs, on one thread and on every thread, beside ``k`` spinning processes."""
    import numba

    import bn.cores as cores

    limit = numba.config.NUMBA_NUM_THREADS
    adaptive = cores.kernel_threads
    results: dict = {}
    for k in busy_counts:
        spinners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(k)]
        try:
            time.sleep(1.0)  # the spinners run, and the monitor has seen them
            for name, data in datasets.items():
                row = {}
                for mode in ("adaptive", "one thread", "every thread"):
                    numba.set_num_threads(1 if mode == "one thread" else limit)
                    if mode == "every thread":
                        cores.kernel_threads = lambda n: n
                    try:
                        bn.pc_stable(data)  # warm: tables and kernels of this mode
                        row[mode] = _timed(data, repeat)
                    finally:
                        cores.kernel_threads = adaptive
                        numba.set_num_threads(limit)
                ratio = row["adaptive"][1] / row["one thread"][1]
                print(
                    f"  {k} busy core(s), {name}: as it runs best {row['adaptive'][0]:.3f} s "
                    f"median {row['adaptive'][1]:.3f} s; one thread {row['one thread'][0]:.3f} / "
                    f"{row['one thread'][1]:.3f} s; every thread {row['every thread'][0]:.3f} / "
                    f"{row['every thread'][1]:.3f} s; as it runs / one thread (medians, beside "
                    f"the same load) {ratio:.2f}"
                )
                results.setdefault(str(k), {})[name] = row | {"ratio_to_one_thread": ratio}
        finally:
            for proc in spinners:
                proc.kill()
                proc.wait()
    return results


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--busy", help="comma-separated counts of busy cores: time ours beside them")
    args = ap.parse_args(argv)
    import numba

    if args.busy:
        datasets = {
            name: bn.sample(network(), rows, np.random.default_rng(seed))
            for name, (network, rows, seed) in CASES.items()
        }
        counts = [int(v) for v in args.busy.split(",")]
        out = {"busy": under_load(datasets, counts, args.repeat)}
        if args.json:
            args.json.write_text(json.dumps(out, indent=1) + "\n")
        return 0

    bandwidth = read_bandwidth()
    print(
        f"read bandwidth {bandwidth / 1e9:.1f} GB/s; {numba.config.NUMBA_NUM_THREADS} numba "
        f"threads on {os.cpu_count()} cores"
    )
    results = {"read_bandwidth_GBps": bandwidth / 1e9, "cases": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for name, (network, rows, seed) in CASES.items():
            data = bn.sample(network(), rows, np.random.default_rng(seed))
            print(f"== {name}: {data.n_rows} x {data.n_cols}")
            mine = ours(data, args.repeat)
            bound = mine["bytes_read"] / bandwidth
            print(
                f"  ours: first {mine['first_s']:.3f} s, best {mine['best_s']:.3f} s, median "
                f"{mine['median_s']:.3f} s ({mine['threads']} threads); best "
                f"{mine['best_s_1_threads']:.3f} s (1 thread); "
                f"{mine['ntests']} tests ({mine['ntests_run']} run), "
                f"{mine['best_s'] / mine['ntests_run'] * 1e6:.1f} us per test run"
            )
            print(
                f"  memory traffic: {mine['bytes_read'] / 1e6:.0f} MB read by the counting "
                f"passes, bound {bound:.3f} s; ours is {mine['best_s'] / bound:.1f}x the bound"
            )
            theirs = bnlearn(data, args.repeat, Path(tmp))
            row = {"rows": data.n_rows, "cols": data.n_cols, "ours": mine, "bound_s": bound}
            if theirs is None:
                print("  bnlearn: no Rscript with bnlearn found (set BNLEARN_LIB); skipped")
            else:
                same = theirs["arcs"] == [tuple(a) for a in mine["arcs"]]
                same_tests = theirs["ntests"] == mine["ntests"]
                ratio = theirs["best_s"] / mine["best_s"]
                ratio_median = theirs["median_s"] / mine["median_s"]
                print(
                    f"  bnlearn {theirs['version']}: best {theirs['best_s']:.3f} s, median "
                    f"{theirs['median_s']:.3f} s, {theirs['ntests']} tests; ours is "
                    f"{ratio:.1f}x faster (best), {ratio_median:.1f}x (median); same arcs "
                    f"{same}, same test count {same_tests}"
                )
                row |= {
                    "bnlearn": theirs,
                    "speedup": ratio,
                    "speedup_median": ratio_median,
                    "same": same and same_tests,
                }
            for part in (row["ours"], row.get("bnlearn") or {}):
                part.pop("arcs", None)
            results["cases"][name] = row
    if args.json:
        args.json.write_text(json.dumps(results, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

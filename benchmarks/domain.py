"""Where the committed tower model was checked: its domain, written into the model.

A model's *domain* is where a closed loop on unused towers reached at least 99% of the
failures prevented, with the towers' count recorded beside each entry. This driver gathers
what the project's studies measured of ``benchmarks/results/models/e2_3stack.json`` (the
heights 1-6 and the cubes of 4 and 6 cm of ``benchmarks/results/transfer.json``, the noise
levels of ``benchmarks/results/noise_e2.json``), measures the heights no study covered (7-10
cubes of E2's offsets, and careful 10-cube towers: offsets within 4 mm, drops 5-15 mm, on
unused seeds, every correction simulated natively) and writes the result into the model's
record (``meta["domain"]``: outside the fingerprint and the checksum, which cover what the
answers depend on). A query outside the domain says so in one line; a height where the loop
was measured to fail (below 99%) is refused unless forced (``--force``).

    python benchmarks/domain.py                 # 2,000 towers per new height, native MuJoCo
    python benchmarks/domain.py --n 300         # a quick look (do not --write it)
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

if __package__ in (None, ""):  # run as a script: make the repository root importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.experiment_common import (  # noqa: E402
    cached_json,
    dataset,
    identity_hash,
    publish,
    versions,
)

GOAL = 0.99  # prevented, for a height, cube or noise to be in the domain
#: (name, cubes, seed, distributions): towers no other study used.
NEW = (
    ("7 cubes", 7, 97, ()),
    ("8 cubes", 8, 98, ()),
    ("9 cubes", 9, 99, ()),
    ("10 cubes", 10, 100, ()),
    ("10 careful cubes", 10, 101,
     ("xOff=uniform(-0.004,0.004)", "yOff=uniform(-0.004,0.004)", "dropOff=uniform(0.005,0.015)")),
)  # fmt: skip


def _args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=2_000, help="test towers per new height")
    ap.add_argument("--model", type=Path, default=Path("benchmarks/results/models/e2_3stack.json"))
    ap.add_argument("--results", type=Path, default=Path("benchmarks/results"))
    ap.add_argument("--out-dir", type=Path, default=Path("data/domain"))
    ap.add_argument("--write", action="store_true", help="write the domain into the model file")
    args = ap.parse_args(argv)
    if args.n < 50:
        ap.error(f"--n={args.n}: expected at least 50 towers")
    return args


def _entry(what: str, value, ev: dict[str, Any], source: str) -> dict[str, Any]:
    b = ev["baseline"]["failures"]
    return {"what": what, "value": value, "towers": ev["n"], "failures": b,
            "stood": ev["n"] - b, "prevented": ev["prevented"],
            "false_alarm_rate": ev["false_alarm_rate"], "source": source}  # fmt: skip


def measured(results: Path) -> list[dict[str, Any]]:
    """What the studies already measured (the committed results pages' records)."""
    out = []
    transfer = json.loads((results / "transfer.json").read_text())
    for h in transfer["heights"]:
        out.append(_entry("cubes", h["cubes"], h["ours"], "benchmarks/transfer.py"))
    for s in transfer["scenes"]:
        if s["cube_size"] != 0.05:
            ev = s["evaluations"]["plan"]
            out.append(_entry("cube_size", s["cube_size"], ev, "benchmarks/transfer.py"))
    noise = json.loads((results / "noise_e2.json").read_text())
    for level in noise["levels"].values():
        ev = level["policies"].get("ours")  # under the noise, with its thresholds
        if ev is not None:
            out.append(_entry("noise_xy", level["xy"], ev, "benchmarks/noise.py"))
    return out


def _measure(args, model, console) -> list[dict[str, Any]]:
    """The closed loop on each new height (cached by its inputs)."""
    import mjxstack
    import search
    from mjxstack.run import Job

    out = []
    for name, cubes, seed, dists in NEW:
        folder = args.out_dir / f"test-c{cubes}-seed{seed}-n{args.n}"
        job = Job(out=str(folder), experiment="e2", n=args.n, seed=seed, cubes=cubes,
                  dists=dists, backend="native")  # fmt: skip
        data = dataset(job, f"{name}: test rollouts", console)
        inputs = {"test": data["identity_sha256"], "model": model.fingerprint,
                  "options": model.options.to_json()}  # fmt: skip

        def build(folder=folder, name=name):
            test = mjxstack.read_dataset(folder).sort_values("sample", kind="stable")
            simulate = search.DataSetSimulator(folder, args.out_dir / "resim", backend="native",
                                               label=name, console=console)  # fmt: skip
            return search.evaluate(model, test, simulate).to_json()

        path = args.out_dir / "eval" / f"{identity_hash(inputs)[:16]}.json"
        ev = cached_json(path, inputs, build)
        entry = _entry("cubes", cubes, ev, f"benchmarks/domain.py (seed {seed})")
        if dists:
            entry["what"], entry["distributions"] = "careful_cubes", list(dists)
        out.append(entry)
    return out


def domain_of(entries: list[dict[str, Any]]) -> dict[str, Any]:
    """The domain from the entries: the heights, cube edges and noise levels whose loop
    reached :data:`GOAL` with at least 30 failures to prevent; the heights measured below it
    are refused (unless forced)."""

    def ok(e):
        return e["prevented"] is not None and e["prevented"] >= GOAL and e["failures"] >= 30

    heights = sorted({e["value"] for e in entries if e["what"] == "cubes" and ok(e)})
    wrong = sorted(
        {e["value"] for e in entries if e["what"] in ("cubes", "careful_cubes") and not ok(e)}
    )
    sizes = sorted([0.05] + [e["value"] for e in entries if e["what"] == "cube_size" and ok(e)])
    noises = [e["value"] for e in entries if e["what"] == "noise_xy" and ok(e)]
    return {
        "goal": GOAL,
        "heights": [h for h in heights if h not in wrong],
        "refused_heights": wrong,
        "cube_sizes": [sizes[0], sizes[-1]],
        "noise_xy": max(noises, default=0.0),
        "entries": entries,
    }


def render(record: dict[str, Any]) -> str:
    d = record["domain"]
    lines = [
        "## Where the tower model was checked",
        "",
        f"Command: `{record['command']}`. A height, cube or noise is in the domain when the "
        f"closed loop on unused towers prevented at least {100 * GOAL:g}% of at least 30 "
        "failures.",
        "",
        "| what | value | towers | failed | stood | prevented | false alarms | source |",
        "|---|---|---|---|---|---|---|---|",
    ]

    def pct(x, digits):
        return "-" if x is None else f"{100 * x:.{digits}f}%"

    for e in d["entries"]:
        lines.append(
            f"| {e['what']} | {e['value']} | {e['towers']:,} | {e['failures']:,} | "
            f"{e['stood']:,} | {pct(e['prevented'], 2)} | {pct(e['false_alarm_rate'], 1)} "
            f"| {e['source']} |"
        )
    lines += [
        "",
        f"Domain: heights {d['heights']}, cube edges {d['cube_sizes'][0]:g}-"
        f"{d['cube_sizes'][1]:g} m, execution noise up to {1000 * d['noise_xy']:g} mm; refused "
        f"(measured below the goal) unless forced: heights {d['refused_heights']}.",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    from rich.console import Console

    import search

    t0 = time.perf_counter()
    args = _args(argv)
    console = Console(stderr=True)
    model = search.load_balance(args.model)
    entries = measured(args.results) + _measure(args, model, console)
    domain = domain_of(entries)
    record = {
        "command": "python benchmarks/domain.py "
        + " ".join(argv if argv is not None else sys.argv[1:]),
        "model": str(args.model),
        "fingerprint": model.fingerprint,
        "n": args.n,
        "domain": domain,
        "versions": versions(),
        "wall_s": time.perf_counter() - t0,
    }
    if args.write:
        model.replace(meta={**model.meta, "domain": domain}).save(args.model)
    publish(args.results, "domain", record, render(record))
    return record


if __name__ == "__main__":
    main()

"""Every height answered from its own evidence: the committed tower model's flag threshold and
target chosen again for each height, on simulated training towers of that height.

For each height of its domain but its own (1, 2 and 4-7 cubes), the committed 3-cube model
(``benchmarks/results/models/e2_3stack.json``), transferred to that height, runs the closed
loop of the held-out choice (``search.balance.selection.threshold_choice``: every setting of
the grid, every correction simulated natively, the rule of ``stackfix choose --kind
balance``) on towers of that height of a seed no other study used; a choice needs 30 towers
that stood and 30 that failed (``--min-each``), and where E2's offsets give fewer the towers
are drawn again with narrower offsets (recorded), else the height is recorded as having no
choice. Then both the 3-cube thresholds and the chosen ones run on unused test towers of that
height. ``--write`` stores the chosen ones in the model (``height_options``, with the record of
each choice in ``meta["height_choices"]``).

    python benchmarks/heights.py --write        # 3,000 choice and 3,000 test towers per height
"""

from __future__ import annotations

import argparse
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

HEIGHTS = (1, 2, 4, 5, 6, 7)
CHOICE_SEED = 110  # + height
TEST_SEED = 120  # + height
NARROW = ("xOff=normal(0,0.01)", "yOff=normal(0,0.01)")  # when E2's offsets leave too few


def _args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=3_000, help="choice towers and test towers")
    ap.add_argument("--model", type=Path, default=Path("benchmarks/results/models/e2_3stack.json"))
    ap.add_argument("--results", type=Path, default=Path("benchmarks/results"))
    ap.add_argument("--out-dir", type=Path, default=Path("data/heights"))
    ap.add_argument("--write", action="store_true", help="store the choices in the model file")
    args = ap.parse_args(argv)
    if args.n < 100:
        ap.error(f"--n={args.n}: expected at least 100 towers")
    return args


def _towers(args, cubes: int, seed: int, dists, role: str, console):
    import mjxstack
    from mjxstack.run import Job

    tag = "narrow-" if dists else ""
    out = args.out_dir / f"{role}-{tag}c{cubes}-seed{seed}-n{args.n}"
    job = Job(out=str(out), experiment="e2", n=args.n, seed=seed, cubes=cubes,
              dists=tuple(dists), backend="native")  # fmt: skip
    data = dataset(job, f"{cubes} cube(s): {role} rollouts", console)
    return out, data, mjxstack.read_dataset(out).sort_values("sample", kind="stable")


def _choice(args, model, cubes: int, console) -> dict[str, Any]:
    """The held-out choice at one height (cached): its record, or why there is none."""
    import search
    from search.balance.selection import threshold_choice

    base = model.replace(height_options={}).for_height(cubes)
    selection = search.BalanceSelection.for_experiment("e2" if cubes > 1 else "e1",
                                                       tradeoff_n=args.n)  # fmt: skip
    refused = None
    for dists in ((), NARROW):
        out, data, towers = _towers(args, cubes, CHOICE_SEED + cubes, dists, "choice", console)
        inputs = {"towers": data["identity_sha256"], "model": model.fingerprint,
                  "selection": selection.to_json(), "step": "height choice"}  # fmt: skip

        def build(out=out, towers=towers):
            simulate = search.DataSetSimulator(
                out, args.out_dir / "resim", backend="native", label=f"{cubes} cube(s)",
                console=console,
            )  # fmt: skip
            try:
                return threshold_choice(base, towers, selection, simulate).to_json()
            except search.InputError as exc:
                return {"refused": str(exc)}

        path = args.out_dir / "eval" / f"choice-{identity_hash(inputs)[:16]}.json"
        rec = cached_json(path, inputs, build)
        if "refused" not in rec:
            c = rec["chosen"]
            return {"cubes": cubes, "seed": CHOICE_SEED + cubes, "distributions": list(dists),
                    "towers": c["n"], "failed": c["baseline_failures"],
                    "stood": c["n"] - c["baseline_failures"], "rule": rec["rule"],
                    "epsilon": c["epsilon"], "target": c["target"],
                    "held_out_prevented": c["prevented"],
                    "held_out_false_alarms": c["false_alarm_rate"]}  # fmt: skip
        refused = rec["refused"]
    return {"cubes": cubes, "no_choice": refused}


def _test(args, model, cubes: int, label: str, console) -> dict[str, Any]:
    import mjxstack
    import search

    out, data, towers = _towers(args, cubes, TEST_SEED + cubes, (), "test", console)
    inputs = {"test": data["identity_sha256"], "model": model.fingerprint,
              "options": model.to_json()["checksum"], "height": cubes}  # fmt: skip

    def build():
        simulate = search.DataSetSimulator(out, args.out_dir / "resim", backend="native",
                                           label=label, console=console)  # fmt: skip
        test = mjxstack.read_dataset(out).sort_values("sample", kind="stable")
        return search.evaluate(model, test, simulate).to_json()

    path = args.out_dir / "eval" / f"test-{identity_hash(inputs)[:16]}.json"
    return cached_json(path, inputs, build)


def render(record: dict[str, Any]) -> str:
    lines = [
        "## Every height from its own evidence",
        "",
        f"Command: `{record['command']}`; each height's thresholds chosen on {record['n']:,} "
        f"towers of that height (seed {CHOICE_SEED} + height), scored on {record['n']:,} unused "
        f"ones (seed {TEST_SEED} + height), native MuJoCo.",
        "",
        "| cubes | chosen on (failed / stood) | epsilon, target | 3-cube thresholds: prevented,"
        " false alarms | its own: prevented, false alarms |",
        "|---|---|---|---|---|",
    ]
    for row in record["heights"]:
        c, old, new = row["choice"], row["three_cube"], row.get("own")
        if "no_choice" in c:
            lines.append(
                f"| {row['cubes']} | no choice ({c['no_choice'][:60]}...) | - | "
                f"{100 * old['prevented']:.2f}%, {100 * old['false_alarm_rate']:.1f}% | - |"
            )
            continue
        narrow = " (narrower offsets)" if c["distributions"] else ""
        lines.append(
            f"| {row['cubes']} | {c['towers']:,} ({c['failed']:,} / {c['stood']:,}){narrow} | "
            f"{c['epsilon']:g}, {c['target']:g} | {100 * old['prevented']:.2f}%, "
            f"{100 * old['false_alarm_rate']:.1f}% | {100 * new['prevented']:.2f}%, "
            f"{100 * new['false_alarm_rate']:.1f}% |"
        )
    lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    from rich.console import Console

    import search

    t0 = time.perf_counter()
    args = _args(argv)
    console = Console(stderr=True)
    model = search.load_balance(args.model)
    plain = model.replace(height_options={})
    choices = {h: _choice(args, model, h, console) for h in HEIGHTS}
    chosen = {
        h: search.SearchOptions(epsilon=c["epsilon"], target=c["target"])
        for h, c in choices.items()
        if "no_choice" not in c
    }
    own = plain.replace(height_options=chosen)
    rows = []
    for h in HEIGHTS:
        three = _test(args, plain, h, f"{h} cube(s), 3-cube thresholds", console)
        row = {"cubes": h, "choice": choices[h], "three_cube": three}
        if h in chosen:
            row["own"] = _test(args, own, h, f"{h} cube(s), own thresholds", console)
        rows.append(row)
    record = {
        "command": "python benchmarks/heights.py "
        + " ".join(argv if argv is not None else sys.argv[1:]),
        "n": args.n,
        "model": str(args.model),
        "fingerprint": model.fingerprint,
        "heights": rows,
        "versions": versions(),
        "wall_s": time.perf_counter() - t0,
    }
    if args.write:
        meta = {**model.meta, "height_choices": {str(h): c for h, c in choices.items()}}
        own.replace(meta=meta).save(args.model)
    publish(args.results, "heights", record, render(record))
    return record


if __name__ == "__main__":
    main()

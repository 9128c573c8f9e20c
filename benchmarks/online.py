"""Re-planning from what was observed against planning ahead, on the same towers and draws.

The committed tower model (``benchmarks/results/models/e2_3stack.json``) runs the closed loop
on unused E2 test towers twice at each execution noise (standard deviations of every executed
xOff/yOff; drops 1 mm): the whole plan corrected before cube 1 (``mode="plan"``) and online
(``mode="online"``: before each cube, the cubes placed are fixed where they landed and their
outcomes are evidence; a flagged plan's correction moves the cubes not yet placed and the
corrected rest is the plan from then on). Both modes answer under the noise with the
thresholds chosen for it, and the hand's draws are the same for a tower in both, so the
difference is the policy's alone; it is reported with the paired standard error of the
difference in prevented failures (the towers that differ).

    python benchmarks/online.py                   # 10,000 towers per level, native MuJoCo
    python benchmarks/online.py --n 2000          # a quick look
"""

from __future__ import annotations

import argparse
import math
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

TEST_SEED = 81  # towers no other experiment uses
NOISE_SEED = 13  # the hand's draws (no other study uses them)
LEVELS = (0.0, 0.001, 0.002, 0.003)  # xy sigma, m
DROP_SD = 0.001
#: The robot's camera (xy sigma, m): online under a 2 mm hand, the placed cubes seen with it.
CAMERAS = (0.0005, 0.001, 0.002)
CAMERA_HAND = 0.002
MODES = ("plan", "online")


def _args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=10_000, help="test towers")
    ap.add_argument("--backend", default="native", help="native (default) or mjx")
    ap.add_argument("--model", type=Path, default=Path("benchmarks/results/models/e2_3stack.json"))
    ap.add_argument("--out-dir", type=Path, default=Path("data/online"))
    ap.add_argument("--results", type=Path, default=Path("benchmarks/results"))
    args = ap.parse_args(argv)
    if args.n < 100:
        ap.error(f"--n={args.n}: expected at least 100 towers")
    return args


def _noise(xy: float) -> str:
    return "none" if xy == 0 else f"xy={xy * 1000:g}mm,drop={DROP_SD * 1000:g}mm"


def _evaluate(
    args, model, test_dir: Path, data: dict, xy: float, mode: str, console, camera: float = 0.0
) -> dict:
    """One closed loop (cached by its inputs): its scores and, per tower, whether it fell
    before and after."""
    import mjxstack
    import search

    noise = _noise(xy)
    seen = f"xy={camera * 1000:g}mm" if camera else None
    inputs = {"test": data["identity_sha256"], "model": model.fingerprint, "mode": mode,
              "noise": noise, "noise_seed": NOISE_SEED, "options": model.to_json()["checksum"],
              "policy": "online carries the corrected plan"}  # fmt: skip
    if seen:
        inputs["observation"] = seen

    def build():
        test = mjxstack.read_dataset(test_dir).sort_values("sample", kind="stable")
        simulate = search.DataSetSimulator(
            test_dir, args.out_dir / "resim", backend=args.backend, label=f"{mode}, {noise}",
            console=console,
        )  # fmt: skip
        ev = search.evaluate(model, test, simulate, mode=mode, noise=noise, execution=noise,
                             noise_seed=NOISE_SEED, observation=seen)  # fmt: skip
        towers = ev.towers.sort_values("sample")
        return {
            "evaluation": ev.to_json(),
            "fell_before": (~towers["baseline_ok"].astype(bool)).astype(int).tolist(),
            "fell_after": (~towers["ok"].astype(bool)).astype(int).tolist(),
        }

    path = args.out_dir / "eval" / f"{identity_hash(inputs)[:16]}.json"
    return cached_json(path, inputs, build)


def paired(plan: dict, online: dict) -> dict[str, Any]:
    """Online against the whole plan on the same towers: the difference in the share of
    failures prevented and its standard error, paired over the failing towers (each tower's
    draws are the same in both modes)."""
    before = plan["fell_before"]
    diff = [
        (1 - b) - (1 - a)  # prevented online (1) minus prevented by the plan (1)
        for fell, a, b in zip(before, plan["fell_after"], online["fell_after"], strict=True)
        if fell
    ]
    n = max(len(diff), 1)
    mean = sum(diff) / n
    var = sum((x - mean) ** 2 for x in diff) / max(n - 1, 1)
    return {
        "failures": len(diff),
        "online_only": sum(1 for x in diff if x > 0),
        "plan_only": sum(1 for x in diff if x < 0),
        "difference": mean,
        "standard_error": math.sqrt(var / n),
    }


def render(record: dict[str, Any]) -> str:
    """The results page section: per noise level, both modes and their paired difference."""
    lines = [
        "## Online re-planning against the whole plan (same towers, same draws)",
        "",
        f"Command: `{record['command']}`; {record['n']:,} unused E2 test towers (seed "
        f"{TEST_SEED}), {record['backend']} MuJoCo, the hand's draws seeded {NOISE_SEED} and "
        "the same for a tower in both modes; both answer under the noise with the thresholds "
        "chosen for it.",
        "",
        "| hand (xy, drop 1 mm) | mode | prevented | false alarms | new failures | flagged |"
        " online - plan (prevented) |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in record["levels"]:
        for mode in MODES:
            e = row[mode]
            diff = ""
            if mode == "online":
                p = row["paired"]
                diff = (
                    f"{100 * p['difference']:+.2f} points (se {100 * p['standard_error']:.2f}; "
                    f"{p['online_only']} towers saved by online only, {p['plan_only']} by the "
                    "plan only)"
                )
            lines.append(
                f"| {row['noise']} | {mode} | {100 * e['prevented']:.2f}% | "
                f"{100 * e['false_alarm_rate']:.1f}% | {e['new_failures']} | {e['flagged']:,} "
                f"| {diff} |"
            )
    hand = _noise(CAMERA_HAND)
    lines += [
        "",
        f"The robot's camera: online under the hand {hand}, each placed cube seen with the "
        "camera's error (its own paired draws): the policy re-plans from where it believes the "
        "cubes are (the observation weighed with the command) with what the camera leaves "
        "unknown in P. Against the whole plan under the same hand:",
        "",
        "| camera | prevented | false alarms | new failures | online - plan (prevented) |",
        "|---|---|---|---|---|",
        "| exact | " + _camera_cells(next(r for r in record["levels"] if r["noise"] == hand)),
    ]
    for row in record.get("cameras", []):
        lines.append(f"| {row['camera']} | " + _camera_cells(row))
    lines.append("")
    return "\n".join(lines)


def _camera_cells(row) -> str:
    e, p = row["online"], row["paired"]
    return (
        f"{100 * e['prevented']:.2f}% | {100 * e['false_alarm_rate']:.1f}% | "
        f"{e['new_failures']} | {100 * p['difference']:+.2f} points (se "
        f"{100 * p['standard_error']:.2f}; {p['online_only']} / {p['plan_only']} towers) |"
    )


def main(argv: list[str] | None = None) -> dict[str, Any]:
    from rich.console import Console

    import search
    from mjxstack.run import Job

    t0 = time.perf_counter()
    args = _args(argv)
    console = Console(stderr=True)
    model = search.load_balance(args.model)
    out = args.out_dir / f"test-e2-seed{TEST_SEED}-n{args.n}"
    job = Job(out=str(out), experiment="e2", n=args.n, seed=TEST_SEED, backend=args.backend)
    data = dataset(job, "online study: test rollouts", console)
    levels = []
    for xy in LEVELS:
        runs = {m: _evaluate(args, model, out, data, xy, m, console) for m in MODES}
        row = {"noise": _noise(xy), "xy": xy}
        row |= {m: runs[m]["evaluation"] for m in MODES}
        row["paired"] = paired(runs["plan"], runs["online"])
        levels.append(row)
    plan_run = _evaluate(args, model, out, data, CAMERA_HAND, "plan", console)  # cached above
    cameras = []
    for cam in CAMERAS:
        run = _evaluate(args, model, out, data, CAMERA_HAND, "online", console, cam)
        cameras.append({"camera": f"xy={cam * 1000:g}mm", "xy": cam,
                        "online": run["evaluation"], "paired": paired(plan_run, run)})  # fmt: skip
    record = {
        "command": "python benchmarks/online.py "
        + " ".join(argv if argv is not None else sys.argv[1:]),
        "n": args.n,
        "backend": args.backend,
        "model": str(args.model),
        "fingerprint": model.fingerprint,
        "data": data,
        "levels": levels,
        "cameras": cameras,
        "versions": versions(),
        "wall_s": time.perf_counter() - t0,
    }
    publish(args.results, "online", record, render(record))
    return record


if __name__ == "__main__":
    main()

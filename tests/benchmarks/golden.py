"""What a driver run must reproduce: its figures, its choices and its report, recorded once.

The drivers' golden files (``tests/benchmarks/data/*.json``) hold what a run at the tests' tiny
scale gives: the same evaluations, the same held-out choices, the same worked examples and the
same report text (wall times, paths, package versions and the command masked) must come out of
every run. They change only on purpose (new physics, a new model): run the driver tests with
``STACKFIX_WRITE_GOLDEN=1`` to record them again, and review the diff.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

DATA = Path(__file__).with_name("data")
_MASKS = (
    (re.compile(r"wall time of this run [\d.]+ s"), "wall time of this run T s"),
    (re.compile(r"data sets took \d+ s"), "data sets took T s"),
    (re.compile(r"simulated this run, [\d.]+ s\)"), "simulated this run, T s)"),
    (re.compile(r"Package versions: [^\n]*"), "Package versions: V"),
    (re.compile(r"Command: `python benchmarks/[^`]*`"), "Command: `CMD`"),
)


def _choices(ours: dict[str, Any] | None) -> dict[str, Any] | None:
    if ours is None:
        return None
    thr = ours["thresholds"]
    return {
        "held_out": ours["held_out"],
        "thresholds": {k: thr[k] for k in ("rule", "held_out_towers", "points", "chosen")},
    }


def _meta(obj):
    """Model records with their learning configuration as the model keeps it: a field left at
    None (no structure intervals, no candidates) is the same as one not recorded, and the goal
    is the model's own (``goal`` in the record)."""
    if isinstance(obj, dict):
        out = {k: _meta(v) for k, v in obj.items()}
        if isinstance(out.get("meta"), dict) and "fingerprint" in out:
            meta = out["meta"]
            out["meta"] = {k: v for k, v in meta.items() if k != "goal" and v is not None}
        return out
    if isinstance(obj, list):
        return [_meta(v) for v in obj]
    return obj


def _masked(rec: dict[str, Any]) -> dict[str, Any]:
    text = rec["markdown"]
    for pattern, repl in _MASKS:
        text = pattern.sub(repl, text)
    return {**rec, "markdown": text}


def view(r: dict[str, Any], root: Path) -> dict[str, Any]:
    """The parts of a driver's result record that a refactor must not change."""
    text = (root / "results" / f"{r['experiment']}.md").read_text()
    out = {
        "evaluations": r["evaluations"],
        "choices": _choices(r.get("ours")),
        "targets": r["targets"],
        "goal": r["goal"],
        "markdown": text.replace(str(root), "ROOT"),
    }
    for key in ("example", "examples", "history", "history_examples", "model", "models"):
        if key in r:
            out[key] = r[key]
    return _masked(_meta(json.loads(json.dumps(out).replace(str(root), "ROOT"))))


def check(r: dict[str, Any], root: Path, name: str) -> list[str]:
    """The differences between a run and its golden file (recorded anew, and none, when
    ``STACKFIX_WRITE_GOLDEN=1``)."""
    import os

    got = view(r, root)
    if os.environ.get("STACKFIX_WRITE_GOLDEN") == "1":
        (DATA / name).write_text(json.dumps(got, indent=1, sort_keys=True) + "\n")
        return []
    return differences(got, golden(name))


def golden(name: str) -> dict[str, Any]:
    return _masked(_meta(json.loads((DATA / name).read_text())))


def differences(got, want, where: str = "") -> list[str]:
    """Where two JSON values differ (paths), for an assertion message; floats agree to nine
    significant digits."""
    if isinstance(want, dict) and isinstance(got, dict):
        diffs = [f"{where}/{k}: missing" for k in want if k not in got]
        diffs += [f"{where}/{k}: unexpected" for k in got if k not in want]
        for k in want:
            if k in got:
                diffs += differences(got[k], want[k], f"{where}/{k}")
        return diffs
    if isinstance(want, list) and isinstance(got, list) and len(want) == len(got):
        return [
            d
            for i, (a, b) in enumerate(zip(got, want, strict=True))
            for d in differences(a, b, f"{where}[{i}]")
        ]
    if isinstance(want, str) and isinstance(got, str) and "\n" in want:
        lines = [
            f"{where} line {i + 1}: {a!r} != {b!r}"
            for i, (a, b) in enumerate(zip(got.splitlines(), want.splitlines(), strict=False))
            if a != b
        ]
        if lines or got != want:
            return lines or [f"{where}: differs in length"]
        return []
    if isinstance(want, float) and isinstance(got, float) and _close(got, want):
        return []
    return [] if got == want else [f"{where}: {str(got)[:300]!r} != {str(want)[:300]!r}"]


def _close(a: float, b: float) -> bool:
    """Equal to the last few bits: the same run on another CPU may round a sum or a
    logarithm differently (numpy's vector kernels differ between instruction sets)."""
    import math

    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-300) or (math.isnan(a) and math.isnan(b))

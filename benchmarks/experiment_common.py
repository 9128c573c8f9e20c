"""Running the steps of an experiment pipeline resumably.

A step is skipped when its output is already on disk *and* was made from the same inputs:

* simulated data sets resume or skip themselves (``mjxstack.run``); :func:`run_dataset` adds a
  rich progress bar and returns the job's summary (``simulated_rows == 0`` when nothing ran);
* any other step (learning a model, building a table, drawing a figure) goes through
  :func:`cached`, which keeps a sidecar ``<output>.inputs.json`` holding a hash of the step's
  inputs (e.g. the training data set's manifest identity and the learning options) and
  rebuilds the output only when that hash changed or the output is missing;
* :func:`confusion`, :func:`versions`, :func:`rate`,
  :func:`pct` and :func:`record_dataset` are the report helpers E1 and E2 share;
* :func:`write_text_if_changed` leaves a file (and its mtime) alone when its content would not
  change, so a derived parameter file does not look new to the next step.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from search.table import atomic_write_text

T = TypeVar("T")

__all__ = [
    "cached",
    "confusion",
    "dataset_identity",
    "identity_hash",
    "pct",
    "rate",
    "record_dataset",
    "run_dataset",
    "versions",
    "write_text_if_changed",
]


def identity_hash(obj: Any) -> str:
    """SHA-256 of the canonical JSON of ``obj`` (sorted keys)."""
    text = json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def dataset_identity(path: str | os.PathLike) -> str:
    """Hash of a complete data set's manifest identity (what determines its rows)."""
    from mjxstack import read_manifest

    manifest = read_manifest(path)
    if manifest.get("status") != "complete":
        msg = f"data set {str(path)!r} is not complete"
        raise RuntimeError(msg)
    return identity_hash({"identity": manifest["identity"], "rows": manifest.get("rows")})


def _atomic_write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, text)


def write_results(results: Path, name: str, record: dict[str, Any], markdown: str) -> None:
    """Write ``NAME.json`` (with its inputs hash) and ``NAME.md`` atomically."""
    record["inputs_sha256"] = identity_hash(
        {k: record[k] for k in ("seeds", "sizes", "epsilon", "alpha", "backend")})
    _atomic_write(results / f"{name}.json", json.dumps(record, indent=2, allow_nan=True) + "\n")
    _atomic_write(results / f"{name}.md", markdown)


def write_text_if_changed(path: str | os.PathLike, text: str) -> bool:
    """Write ``text`` atomically unless the file already holds it; True if it was written."""
    p = Path(path)
    if p.exists() and p.read_text(encoding="utf-8") == text:
        return False
    _atomic_write(p, text)
    return True


def _sidecar(path: Path) -> Path:
    return path.with_name(path.name + ".inputs.json")


def cached(
    path: str | os.PathLike,
    inputs: dict[str, Any],
    build: Callable[[], T],
    save: Callable[[T, Path], None],
    load: Callable[[Path], T],
) -> tuple[T, bool]:
    """Load ``path`` if it was made from ``inputs``, else ``build()`` and ``save`` it.

    Returns ``(value, reused)``. The sidecar is written after the output, so an interrupted
    step is redone on the next run.
    """
    p = Path(path)
    side = _sidecar(p)
    key = identity_hash(inputs)
    if p.exists() and side.exists():
        try:
            rec = json.loads(side.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            rec = {}
        if rec.get("inputs_sha256") == key:
            return load(p), True
    value = build()
    p.parent.mkdir(parents=True, exist_ok=True)
    side.unlink(missing_ok=True)
    save(value, p)
    _atomic_write(side, json.dumps({"inputs_sha256": key, "inputs": inputs}, indent=2,
                                   sort_keys=True, default=str) + "\n")
    return value, False


def run_dataset(job, label: str, console=None) -> dict[str, Any]:
    """Run (or resume, or skip) an ``mjxstack.run.Job`` with a progress bar; its summary."""
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    from mjxstack.run import execute, prepare

    console = console or Console(stderr=True)
    prepared = prepare(job)
    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TimeElapsedColumn(), TimeRemainingColumn(), console=console,
                  transient=False) as bar:
        task = bar.add_task(label, total=0)

        def progress(done: int, added: int) -> None:
            if added:
                bar.update(task, total=(bar.tasks[task].total or 0) + added)
            if done:
                bar.advance(task, done)

        summary = execute(*prepared, progress=progress, log=bar.console.print)
    return summary


# ----------------------------------------------------------------------------- shared helpers
def record_dataset(datasets: dict[str, dict[str, Any]], name: str, path: str | os.PathLike,
                   summary: dict[str, Any]) -> None:
    """Add one data set's summary: rows, rows simulated this run and the time that took, the
    time its simulation took when it was made (from its manifest), identity."""
    from mjxstack import read_manifest

    datasets[name] = {"path": str(path), "rows": summary["rows"],
                      "simulated_rows": summary["simulated_rows"],
                      "failure_rate": summary["failure_rate"],
                      "sim_wall_s": summary["wall_s"],
                      "made_in_s": read_manifest(path).get("wall_s"),
                      "identity_sha256": dataset_identity(path)}


def simulation_seconds(datasets: dict[str, dict[str, Any]]) -> float:
    """Total simulation time of the data sets when they were made (first runs included)."""
    return float(sum(d.get("made_in_s") or 0.0 for d in datasets.values()))


def rate(x, n) -> float:
    return float(x) / n if n else float("nan")


def pct(x: float | None, digits: int = 1) -> str:
    return "n/a" if x is None else f"{100 * x:.{digits}f}%"


def confusion(actual_ok, predicted_ok) -> dict[str, Any]:
    """2 x 2 counts and fractions of all rows, false-alarm and missed-failure rates."""
    n = len(actual_ok)
    counts = {
        "actually_success": {"predicted_success": int((actual_ok & predicted_ok).sum()),
                             "predicted_failure": int((actual_ok & ~predicted_ok).sum())},
        "actually_failure": {"predicted_success": int((~actual_ok & predicted_ok).sum()),
                             "predicted_failure": int((~actual_ok & ~predicted_ok).sum())},
    }
    fractions = {a: {b: rate(v, n) for b, v in row.items()} for a, row in counts.items()}
    n_ok = int(actual_ok.sum())
    return {"n": n, "counts": counts, "fractions": fractions,
            "false_alarm_rate": rate(counts["actually_success"]["predicted_failure"], n_ok),
            "missed_failure_rate": rate(counts["actually_failure"]["predicted_success"],
                                        n - n_ok)}


def versions() -> dict[str, str]:
    """Versions of the packages behind a result (simulation, learning, figures)."""
    import sys
    from importlib import metadata

    from mjxstack.dataset import package_versions

    out = package_versions()
    for name in ("networkx", "scipy", "matplotlib", "rich"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    out["python"] = sys.version.split()[0]
    return out

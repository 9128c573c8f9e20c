"""The bookkeeping the experiment drivers share: data sets, cached outputs, result files.

A driver is a recipe of library calls; what it needs beyond the library is bookkeeping:

* :func:`dataset`: run (or resume, or skip) a ``mjxstack.rollout`` job with a progress bar;
* :func:`cached`: rebuild an output (model, table, figure) only when its inputs changed; a
  sidecar ``<output>.inputs.json`` holds the hash of the inputs;
* :func:`write_results`, :func:`versions`, :func:`pct`: the result files.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from stackfix.files import atomic_write_text

T = TypeVar("T")

__all__ = [
    "cached",
    "dataset",
    "dataset_identity",
    "identity_hash",
    "pct",
    "publish_model",
    "render_example",
    "simulation_seconds",
    "versions",
    "write_results",
]


def identity_hash(obj: Any) -> str:
    """SHA-256 of the canonical JSON of ``obj`` (sorted keys)."""
    text = json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def dataset_identity(path: str | os.PathLike) -> str:
    """Hash of a complete data set's manifest identity (what determines its rows)."""
    from mjxstack import identity_sha256, read_manifest

    manifest = read_manifest(path)
    if manifest.get("status") != "complete":
        msg = f"data set {str(path)!r} is not complete"
        raise RuntimeError(msg)
    return identity_sha256(manifest["identity"])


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
    side = p.with_name(p.name + ".inputs.json")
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
    atomic_write_text(
        side,
        json.dumps({"inputs_sha256": key, "inputs": inputs}, indent=2, sort_keys=True, default=str)
        + "\n",
    )
    return value, False


def dataset(job, label: str, console=None) -> dict[str, Any]:
    """Run (or resume, or skip) a ``mjxstack.run.Job``; a record of the data set.

    The record holds the path, rows, rows simulated this run and the time that took, the time
    the data set took when it was made (from its manifest) and its identity hash.
    """
    from mjxstack import read_manifest, rollout_progress
    from mjxstack.run import execute, prepare

    with rollout_progress(label, console) as (progress, log):
        summary = execute(*prepare(job), progress=progress, log=log)
    return {
        "path": str(job.out),
        "rows": summary["rows"],
        "simulated_rows": summary["simulated_rows"],
        "failure_rate": summary["failure_rate"],
        "sim_wall_s": summary["wall_s"],
        "made_in_s": read_manifest(job.out).get("wall_s"),
        "identity_sha256": dataset_identity(job.out),
    }


def cached_json(path: str | os.PathLike, inputs: dict[str, Any], build: Callable[[], Any]) -> Any:
    """:func:`cached` for a JSON value (an evaluation's record, a choice's)."""

    def save(obj, p: Path) -> None:
        atomic_write_text(p, json.dumps(obj) + "\n")

    def load(p: Path):
        return json.loads(Path(p).read_text(encoding="utf-8"))

    return cached(path, inputs, build, save, load)[0]


def publish(results: Path, name: str, record: dict[str, Any], page: str) -> None:
    """Write a study's ``NAME.json`` and ``NAME.md`` into ``results`` atomically, and print the
    page."""
    results.mkdir(parents=True, exist_ok=True)
    atomic_write_text(results / f"{name}.json", json.dumps(record, indent=1) + "\n")
    atomic_write_text(results / f"{name}.md", page)
    print(page)


def write_results(results: Path, name: str, record: dict[str, Any], markdown: str) -> None:
    """Write ``NAME.json`` (with the hash of its inputs) and ``NAME.md`` atomically."""
    record["inputs_sha256"] = identity_hash(
        {k: record[k] for k in ("seeds", "sizes", "epsilon", "alpha", "backend")}
    )
    atomic_write_text(results / f"{name}.json", json.dumps(record, indent=2, allow_nan=True) + "\n")
    atomic_write_text(results / f"{name}.md", markdown)


def backend_note(backend: str) -> list[str]:
    """The note a results page makes of a run simulated without MJX."""
    return (
        [] if backend == "mjx" else [f"Simulated with the `{backend}` backend (MuJoCo C), not MJX."]
    )


def closing_sections(r: dict[str, Any], *, timed: bool) -> list[str]:
    """The last sections of a results page: where we differ from the paper (the record's
    notes) and the provenance (package versions; data sets, with their simulation time if
    ``timed``)."""

    def data_set(k: str, v: dict[str, Any]) -> str:
        took = f", {v['sim_wall_s']:.1f} s" if timed else ""
        rows = f"{v['rows']:,} rows, {v['simulated_rows']:,} simulated this run{took}"
        return f"{k}: `{v['path']}` ({rows})"

    return [
        "## Where we differ from the paper, and why",
        "",
        *(f"- {note}" for note in r["notes"]),
        "",
        "## Provenance",
        "",
        "Package versions: " + ", ".join(f"{k} {v}" for k, v in r["versions"].items()) + ".",
        "",
        "Data sets: " + "; ".join(data_set(k, v) for k, v in r["datasets"].items()) + ".",
        "",
    ]


def simulation_seconds(datasets: dict[str, dict[str, Any]]) -> float:
    """Total simulation time of the data sets when they were made (first runs included)."""
    return float(sum(d.get("made_in_s") or 0.0 for d in datasets.values()))


def pct(x: float | None, digits: int = 1) -> str:
    return "n/a" if x is None or x != x else f"{100 * x:.{digits}f}%"


def versions() -> dict[str, str]:
    """Versions of the packages behind a result (simulation, learning, figures)."""
    import sys
    from importlib import metadata

    from mjxstack import package_versions

    out = package_versions()
    for name in ("networkx", "scipy", "matplotlib", "rich"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    out["python"] = sys.version.split()[0]
    return out


def stack_note(r: dict[str, Any]) -> str:
    """The simulator stack a result was simulated with (benchmarks/README.md chose it)."""
    v = r["versions"]
    return (
        f"Simulated with jax {v['jax']}, jaxlib {v['jaxlib']}, mujoco {v['mujoco']} and "
        f'mujoco-mjx {v["mujoco-mjx"]} (the stack chosen in `benchmarks/README.md`, "Choosing '
        'the simulator stack"), Newton 6 iterations, at rest judged on the pose over 0.1 s.'
    )


def publish_model(model, path: Path) -> str:
    """Write a model into the results (``benchmarks/results/models/``) unless it is there
    already; returns the path as the results name it."""
    import tempfile

    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        fresh = Path(tmp) / path.name
        model.save(fresh)
        if not path.exists() or path.read_bytes() != fresh.read_bytes():
            atomic_write_text(path, fresh.read_text())
    return f"benchmarks/results/models/{path.name}"


def render_example(
    results: Path,
    name: str,
    original: dict[str, float],
    corrected: dict[str, float],
    *,
    labels: tuple[str, str],
    caption: str,
) -> str | None:
    """A worked example rendered (``mjxstack.render``): the original and the corrected action
    side by side, as ``RESULTS/NAME.gif`` and ``NAME.png``; cached on its inputs. Returns the
    PNG's name, or None when no off-screen renderer works here (the results say so)."""
    import numpy as np

    from mjxstack.render import RenderError, record, write_comparison
    from stackfix.variables import CUBE_TREATMENTS

    def tower(values):
        n = len(values) // 3
        return np.array([[values[f"{k}_{i}"] for k in CUBE_TREATMENTS] for i in range(1, n + 1)])

    gif = results / f"{name}.gif"
    inputs = {
        "step": "render",
        "original": original,
        "corrected": corrected,
        "labels": list(labels),
        "caption": caption,
        "version": 1,
    }

    def build():
        return write_comparison(
            record(tower(original)),
            record(tower(corrected)),
            gif,
            labels=labels,
            caption=caption,
            size=(280, 210),
            fps=20,
        )

    try:
        cached(gif, inputs, build, lambda _v, _p: None, lambda p: None)
    except RenderError:
        return None
    return f"{name}.png"

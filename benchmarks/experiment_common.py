"""The steps the experiment drivers share: data sets, cached models and tables, the simulator.

A driver is a recipe of library calls; what it needs beyond the library is bookkeeping:

* :func:`dataset`: run (or resume, or skip) a ``mjxstack.rollout`` job with a progress bar;
* :func:`cached`: rebuild an output (model, table, figure) only when its inputs changed; a
  sidecar ``<output>.inputs.json`` holds the hash of the inputs;
* :func:`simulator`: ``mjxstack.resimulate`` with the test data's physics, a progress bar and a
  store folder, as the ``simulate`` argument of ``search.evaluate``;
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
    "simulator",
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


def simulator(
    test_dir: str | os.PathLike,
    store: str | os.PathLike,
    *,
    backend: str,
    batch: int,
    workers: int,
    label: str,
    console=None,
    records: list[dict[str, Any]] | None = None,
):
    """``simulate(plans)`` for ``search.evaluate``: the test data's physics, kept in ``store``.

    Each call appends ``{"label", "rows", "wall_s"}`` to ``records`` (``wall_s`` is about 0 when
    the store already held those plans).
    """
    import time

    from mjxstack import PhysicsConfig, read_manifest, resimulate, rollout_progress

    physics = PhysicsConfig.from_dict(read_manifest(test_dir)["identity"]["physics"])

    def simulate(plans):
        t0 = time.perf_counter()
        with rollout_progress(label, console) as (progress, log):
            frame = resimulate(
                plans,
                physics=physics,
                backend=backend,
                batch=batch,
                workers=workers,
                store=store,
                progress=progress,
                log=log,
            )
        if records is not None:
            records.append(
                {"label": label, "rows": len(plans), "wall_s": round(time.perf_counter() - t0, 3)}
            )
        return frame

    return simulate


def write_results(results: Path, name: str, record: dict[str, Any], markdown: str) -> None:
    """Write ``NAME.json`` (with the hash of its inputs) and ``NAME.md`` atomically."""
    record["inputs_sha256"] = identity_hash(
        {k: record[k] for k in ("seeds", "sizes", "epsilon", "alpha", "backend")}
    )
    atomic_write_text(results / f"{name}.json", json.dumps(record, indent=2, allow_nan=True) + "\n")
    atomic_write_text(results / f"{name}.md", markdown)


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


def add_arguments(
    ap,
    *,
    unit: str,
    train_n: int,
    test_n: int,
    seeds: tuple[int, int],
    out_dir: str,
    grid: str,
    min_supports: str,
    tradeoff_n: int,
    targets: str = "eps,0.9,0.95,0.98",
) -> None:
    """The options both experiment drivers take: sizes and seeds, simulator, our model."""
    from pathlib import Path as _Path

    ap.add_argument("--train-n", type=int, default=train_n, help=f"training {unit}")
    ap.add_argument("--test-n", type=int, default=test_n, help=f"test {unit}")
    ap.add_argument("--train-seed", type=int, default=seeds[0])
    ap.add_argument("--test-seed", type=int, default=seeds[1])
    ap.add_argument("--epsilon", type=float, default=0.8, help="flag threshold (the paper's)")
    ap.add_argument("--alpha", type=float, default=0.05, help="PC-stable significance level")
    ap.add_argument("--out-dir", type=_Path, default=_Path(out_dir))
    ap.add_argument("--results", type=_Path, default=_Path("benchmarks/results"))
    ap.add_argument("--backend", choices=("mjx", "native"), default="mjx")
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--workers", type=int, default=0, help="0: one per core (MJX)")
    ap.add_argument("--no-figure", action="store_true", help="skip the PNGs (matplotlib)")
    ap.add_argument(
        "--grid", default=grid, help="our model: candidate discretizations and x/y interval counts"
    )
    ap.add_argument("--drop-intervals", type=int, default=3)
    ap.add_argument(
        "--max-sx",
        type=lambda v: None if v == "none" else int(v),
        default=2,
        help="our model: PC-stable's largest conditioning set ('none': no limit)",
    )
    ap.add_argument("--epsilons", default="0.5,0.6,0.7,0.8,0.9,0.95")
    ap.add_argument(
        "--targets",
        default=targets,
        help="correction targets tried ('eps': the flag threshold itself)",
    )
    ap.add_argument("--min-supports", default=min_supports)
    ap.add_argument(
        "--tradeoff-n",
        type=int,
        default=tradeoff_n,
        help=f"held-out training {unit} simulated for the trade-off",
    )
    ap.add_argument("--no-ours", action="store_true", help="only the paper's model(s)")


def check_arguments(ap, args, sizes: tuple[str, ...] = ("train_n", "test_n")) -> None:
    if args.train_seed == args.test_seed:
        ap.error("--train-seed and --test-seed must differ (the paper tests on another seed)")
    for name in sizes:
        if getattr(args, name) < 2:
            ap.error(f"--{name.replace('_', '-')} must be >= 2")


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
    from stackfix.variables import KINDS

    def tower(values):
        n = len(values) // 3
        return np.array([[values[f"{k}_{i}"] for k in KINDS] for i in range(1, n + 1)])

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

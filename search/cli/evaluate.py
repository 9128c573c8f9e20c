"""``stackfix evaluate``: the closed loop on a test data set, scored (:func:`search.evaluate`)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from mjxstack.run import CLUSTERS, Job
from mjxstack.simulate import BACKENDS
from search.cli import _options as o
from search.cli._output import print_evaluation, stderr_console

__all__ = ["app"]

Backend = o.choice("Backend", BACKENDS)
Cluster = o.choice("Cluster", CLUSTERS)


def evaluate(
    source: o.SOURCE,
    test_data: Annotated[
        Path,
        typer.Argument(
            metavar="TEST_DATA", help="Test towers: mjxstack.rollout directory, .csv or .parquet."
        ),
    ],
    online: Annotated[
        bool,
        typer.Option(
            "--online",
            help="Correct cube by cube, given the cubes placed and their outcomes "
            "(needs the model file).",
        ),
    ] = False,
    backend: Annotated[
        Backend | None,
        typer.Option("--backend", help="Simulator of the corrections; default: the test data's."),
    ] = None,
    workers: Annotated[
        int, typer.Option("--workers", min=0, help="Simulation processes (0: one per core).")
    ] = Job.workers,
    batch: Annotated[
        int, typer.Option("--batch", min=1, help="Lanes simulated together.")
    ] = Job.batch,
    cluster: Annotated[
        Cluster,
        typer.Option("--cluster", help="Where corrections are simulated: local or ray tasks."),
    ] = Cluster(Job.cluster),
    work: Annotated[
        Path | None,
        typer.Option(
            "--work",
            help="Keep the re-simulated data sets here (resumable); default: a temporary folder.",
        ),
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option("--out", "-o", callback=o.writable, help="Write the results as JSON."),
    ] = None,
    towers: Annotated[
        Path | None,
        typer.Option(
            "--towers",
            callback=o.writable,
            help="Write one row per test tower (flag, corrected plan, outcomes) as CSV.",
        ),
    ] = None,
    as_json: o.JSON = False,
) -> None:
    """Closed loop: predict every test tower, correct, re-simulate the corrections, score."""
    from search.batch import write_csv
    from search.closed_loop import evaluate_files
    from stackfix.files import atomic_write_text

    ev, record = evaluate_files(
        source,
        test_data,
        online=online,
        backend=Backend(backend).value if backend else None,
        workers=workers,
        batch=batch,
        work=work,
        cluster=Cluster(cluster).value,
        console=None if as_json else stderr_console(),
        quiet=as_json,
    )
    if out is not None:
        atomic_write_text(out, json.dumps(record, indent=2) + "\n")
    if towers is not None:
        write_csv(ev.towers, towers)
    if as_json:
        typer.echo(json.dumps(record))
        return
    print_evaluation(ev, record)


app = o.command(evaluate)

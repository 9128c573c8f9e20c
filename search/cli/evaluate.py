"""``stackfix evaluate``: the closed loop on a test data set, scored (:func:`search.evaluate`)."""

from __future__ import annotations

import json
from typing import Annotated

import typer

from search.cli import _options as o
from search.cli import _simulation as sim
from search.cli._output import print_evaluation, stderr_console

__all__ = ["app"]


@sim.with_simulation(*sim.SIMULATION_OPTIONS)
def evaluate(
    source: o.SOURCE,
    test_data: o.data_set(
        "TEST_DATA", "Test towers: mjxstack.rollout directory, .csv or .parquet."
    ),
    online: Annotated[
        bool,
        typer.Option(
            "--online",
            help="Correct cube by cube, given the cubes placed and their outcomes "
            "(needs the model file).",
        ),
    ] = False,
    out: o.output("Write the results as JSON.") = None,
    towers: o.output(
        "Write one row per test tower (flag, corrected plan, outcomes) as CSV.", "--towers"
    ) = None,
    as_json: o.JSON = False,
    *,
    simulation: dict,
) -> None:
    """Closed loop: predict every test tower, correct, re-simulate the corrections, score."""
    from search.evaluation.files import evaluate_files
    from search.paper.batch import write_csv
    from stackfix.files import atomic_write_text

    ev, record = evaluate_files(
        source,
        test_data,
        online=online,
        **simulation,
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

"""``stackfix evaluate``: the closed loop on a test data set, scored (:func:`search.evaluate`)."""

from __future__ import annotations

import functools
import json
from typing import Annotated

import typer

from search.cli import _options as o
from search.cli import _simulation as sim
from search.cli._output import print_evaluation, stderr_console
from search.core.options import SearchOptions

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
    noise: o.NOISE = None,
    execution_noise: Annotated[
        str | None,
        typer.Option(
            "--execution-noise",
            callback=o.checked(functools.partial(SearchOptions.check, "noise")),
            help="Execute every plan, corrected or not, with this error of the robot's hand "
            "(e.g. 'xy=2mm,drop=1mm'; the same draws for a tower whatever its plan): the "
            "baseline is the uncorrected plans so executed, and --online re-plans from where "
            "each cube really landed. Default: plans are executed exactly.",
        ),
    ] = None,
    observation_noise: Annotated[
        str | None,
        typer.Option(
            "--observation-noise",
            callback=o.checked(functools.partial(SearchOptions.check, "noise")),
            help="With --online and --execution-noise: the error of the camera the robot sees "
            "each placed cube through (e.g. 'xy=1mm'): it re-plans from where it believes the "
            "cubes are, with what the camera leaves unknown in P (a balance model).",
        ),
    ] = None,
    noise_seed: Annotated[
        int,
        typer.Option(
            "--noise-seed", min=0, max=2**63 - 1, help="Seed of the hand's and camera's errors."
        ),
    ] = 0,
    force: o.FORCE = False,
    out: o.output("Write the results as JSON.") = None,
    towers: o.output(
        "Write one row per test tower (flag, corrected plan, outcomes) as CSV.", "--towers"
    ) = None,
    as_json: o.JSON = False,
    *,
    simulation: dict,
) -> None:
    """Closed loop: predict every test tower, correct, re-simulate the corrections, score."""
    from search.core.frames import write_csv
    from search.evaluation.files import evaluate_files
    from stackfix.files import atomic_write_text

    ev, record = evaluate_files(
        source,
        test_data,
        online=online,
        noise=noise,
        execution=execution_noise,
        noise_seed=noise_seed,
        observation=observation_noise,
        force=force,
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
    for note in ev.notes:
        typer.echo(f"note: {note}")


app = o.command(evaluate)

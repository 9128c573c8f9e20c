"""``stackfix predict``, ``correct`` and ``explain``: queries about one action (or a CSV of them).

Each command opens its source (a model or a table, by content; ``--table`` answers a model's
query from its table), builds one :class:`search.Query` from its options and asks the query
engine (:func:`search.predict`, :func:`search.correct`, :func:`search.explanation`,
:func:`search.correct_many`). The fast query path for a robot is the Python API
(:class:`search.LookupTable`), not this command line.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from search.cli import _options as o
from search.cli._output import fmt_p, print_correction, render_correction, text_table
from search.core.errors import InputError
from search.core.query import Query
from stackfix.files import STDOUT

__all__ = ["correct_app", "explain_app", "predict_app"]


@o.with_query(
    "evidence", "fixed", "method", "samples", "seed", "clip", "noise", "cube_size", "force"
)
def predict(
    source: o.SOURCE,
    values: o.VALUES = None,
    table: o.TABLE = None,
    as_json: o.JSON = False,
    *,
    q: Query,
) -> None:
    """Success probability of one action and the intervals it falls in."""
    import search

    src, action = search.open_source(source, table), o.values_of(values)
    pred = search.predict(src, action, q)
    out = pred.to_json()
    notes = search.domain_notes(src, action, q)
    if as_json:
        typer.echo(json.dumps(out | ({"notes": notes} if notes else {})))
        return
    rows = [[n, f"{v:g}", pred.input_intervals[n]] for n, v in pred.input.items()]
    typer.echo(
        text_table(f"P({pred.goal})", ["variable", "value", "interval"], rows, frozenset({1}))
    )
    extra = (
        f" ({out['n_accepted']} of {out['n_samples']} samples accepted)"
        if pred.method == "logic"
        else ""
    )
    if "noise" in pred.sampling:
        extra += (
            f" under execution noise {q.noise.label()} (exactly as planned: "
            f"{fmt_p(pred.sampling['p_without_noise'])})"
        )
    typer.echo(f"P({pred.goal}) = {fmt_p(out['p'])} [{pred.method}]{extra}")
    _notes(notes)


def _notes(notes, err: bool = False) -> None:
    """What the answer is outside of, a line each."""
    for note in notes:
        typer.echo(f"note: {note}", err=err)


def _correct_csv(src, q: Query, input_csv: Path, out: Path, as_json: bool) -> None:
    """Many actions from a CSV, corrected into a CSV (the input of ``mjxstack.rollout``)."""
    import search
    from search.core.frames import write_csv
    from stackfix.csvfile import read_csv

    frame = read_csv(input_csv, "input file", InputError)
    try:
        fixed = search.correct_many(src, frame, q)
    except InputError as exc:
        msg = f"{str(input_csv)!r}: {exc}"
        raise type(exc)(msg) from None
    write_csv(fixed, out)
    _notes(search.domain_notes(src, frame, q), err=True)
    summary = {
        "rows": len(fixed),
        "corrected": int((fixed["changed"] != "").sum()),
        "unreached": int((fixed["reached"] == 0).sum()),
        "out": str(out),
    }
    typer.echo(
        json.dumps(summary)
        if as_json
        else f"{summary['rows']} actions, {summary['corrected']} corrected, "
        f"{summary['unreached']} cannot reach the target -> {out}",
        err=str(out) == STDOUT,  # the CSV is standard output
    )


def _one_row(c):
    """One correction as the one-row frame a corrected CSV holds."""
    import pandas as pd

    row = {
        "sample": 0,
        **c.corrected,
        "p_current": c.p_current,
        "p_solution": c.p_solution,
        "changed": ";".join(c.changed),
        "reached": int(c.reached),
    }
    return pd.DataFrame([row])


@o.with_query(*o.QUERY_OPTIONS)
def correct(
    source: o.SOURCE,
    values: o.VALUES = None,
    table: o.TABLE = None,
    input_csv: Annotated[
        Path | None,
        typer.Option("--input", help="CSV of many actions (xOff_i, yOff_i, dropOff_i[, sample])."),
    ] = None,
    out: o.output(
        "Write corrected actions as a CSV for `mjxstack.rollout --params`.", stream=True
    ) = None,
    render: o.RENDER = None,
    as_json: o.JSON = False,
    *,
    q: Query,
) -> None:
    """Predict and prevent (Algorithm 2): the closest correction that makes the action succeed."""
    import search
    from search.core.frames import write_csv

    src = search.open_source(source, table)
    if input_csv is not None:
        if values:
            msg = "give either NAME=VALUE pairs or --input FILE.csv, not both"
            raise InputError(msg)
        if out is None:
            msg = "--input needs --out FILE.csv for the corrected actions"
            raise InputError(msg)
        _correct_csv(src, q, input_csv, out, as_json)
        return
    action = o.values_of(values)
    c = search.correct(src, action, q)
    notes = search.domain_notes(src, action, q)
    if render is not None:
        render_correction(c, render)
    if out is not None:
        write_csv(_one_row(c), out)
    if as_json:
        record = c.to_json() | ({"notes": notes} if notes else {})
        typer.echo(json.dumps(record), err=str(out) == STDOUT)
    else:  # when the CSV is standard output, the words go to stderr
        print_correction(c, f"Correction for {c.goal}", err=str(out) == STDOUT)
        _notes(notes, err=str(out) == STDOUT)


@o.with_query(
    "epsilon", "target", "min_support", "fixed", "evidence", "tie_break", "clip", "noise", "force"
)
def explain(
    source: o.SOURCE,
    values: o.VALUES = None,
    table: o.TABLE = None,
    render: o.RENDER = None,
    as_json: o.JSON = False,
    *,
    q: Query,
) -> None:
    """Contrastive explanation of a failed action: what differs from the closest success."""
    import search

    src = search.open_source(source, table)
    action = o.values_of(values)
    obj = search.explanation(src, action, q)
    if render is not None:
        render_correction(search.correct(src, action, q), render)
    typer.echo(json.dumps(obj) if as_json else obj["explanation"])
    if not as_json:
        _notes(obj.get("notes", ()))


predict_app = o.command(predict)
correct_app = o.command(correct)
explain_app = o.command(explain)

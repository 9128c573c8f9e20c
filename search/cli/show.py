"""``stackfix show``: a model's variables, intervals, DAG and options, and its figure, as its
kind's plugin says them (:meth:`search.core.plugin.ModelKind.show`)."""

from __future__ import annotations

import json
from typing import Annotated

import typer

from search.cli import _options as o

__all__ = ["app"]


def show(
    model_path: o.MODEL,
    plot: o.output(
        "Write a PNG of the DAG and the success probability (paper Fig. 4).", "--plot"
    ) = None,
    counts: Annotated[
        bool,
        typer.Option("--counts", help="With --plot: the training rows behind each cell."),
    ] = False,
    as_json: o.JSON = False,
) -> None:
    """Variables and intervals, the DAG, and optionally a figure."""
    from search import kinds
    from search.cli._output import text_table
    from search.core.plugin import Flags
    from search.core.sources import require_model

    model = require_model(model_path)
    kind = kinds.of_source(model)
    given = {"--counts": True} if counts else {}
    kind.refuse("show", given)
    shown = kind.plugin.show(model, plot, Flags(given))
    if as_json:
        typer.echo(json.dumps(shown.record))
        return
    for t in shown.tables:
        typer.echo(text_table(t.title, list(t.headers), [list(r) for r in t.rows]))
    for line in shown.lines:
        typer.echo(line)
    if plot is not None:
        typer.echo(f"figure -> {plot}")


app = o.command(show)

"""``stackfix table build`` and ``stackfix table export``: lookup tables of a model (the
registry's :data:`search.kinds.TABLES`; a model of a kind with tables builds its own,
:meth:`search.CorrectionModel.table`)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from search.cli import _options as o
from search.cli._output import steps
from search.core.query import Query
from search.kinds import TABLES
from stackfix.cli import OneLineErrorsCommand, OneLineErrorsGroup, typer_app

__all__ = ["app"]

TableFormat = o.choice("TableFormat", TABLES.formats)
ExportFormat = o.choice("ExportFormat", TABLES.exports)

app = typer_app(
    cls=OneLineErrorsGroup,
    name="table",
    help="Build and export lookup tables.",
    no_args_is_help=True,
)


@app.command("build", cls=OneLineErrorsCommand)
@o.with_query("epsilon", "target", "min_support", "fixed", "evidence", "tie_break")
def table_build(
    model_path: o.MODEL,
    out: o.output("Table file to write.", required=True),
    fmt: Annotated[
        TableFormat | None,
        typer.Option(
            "--format",
            help="json or binary (memory-mapped); default: binary above 250,000 states.",
        ),
    ] = None,
    as_json: o.JSON = False,
    *,
    q: Query,
) -> None:
    """Build the lookup table: p, correction, its p and distance for every treatment state.

    Options left out are the model's own (the ones chosen for it when it was learned).
    """
    import numpy as np

    from search.core.sources import require_model

    with steps(4, as_json) as step:
        step("loading model")
        model = require_model(model_path, tables=True)
        model.check(q)
        tab = model.table(model.query_options(q), fixed=q.fixed, evidence=q.evidence,
                          progress=step)  # fmt: skip
        step("writing table")
        written = tab.save(out, TableFormat(fmt).value if fmt else None)
    n_ok = int(np.count_nonzero(~tab.options.flags(np.asarray(tab.p))))
    n_unreached = int(tab.n_states - np.count_nonzero(tab.reached))
    summary = {
        "table": str(out),
        "format": written,
        "states": tab.n_states,
        "above_epsilon": n_ok,
        "unreached": n_unreached,
        "options": tab.options.to_json(),
        "fixed": list(tab.fixed),
        "evidence": tab.evidence,
    }
    typer.echo(
        json.dumps(summary)
        if as_json
        else f"{tab.n_states:,} states ({n_ok:,} above epsilon {tab.epsilon:g}, {n_unreached:,} "
        f"cannot reach target {tab.target:g}) -> {out} ({written})"
    )


@app.command("export", cls=OneLineErrorsCommand)
def table_export(
    table_path: Annotated[Path, typer.Argument(metavar="TABLE", help="Table file.")],
    fmt: Annotated[
        ExportFormat, typer.Option("--format", "-f", help="csv or json (one object per state).")
    ] = ExportFormat(TABLES.exports[0]),
    out: o.output("Output file; default: TABLE with .csv / .rows.json.", stream=True) = None,
) -> None:
    """Export a table as CSV or row-wise JSON."""
    from stackfix.cli import PathClashError
    from stackfix.files import STDOUT

    kind = ExportFormat(fmt).value
    dest = out or table_path.with_suffix(".csv" if kind == "csv" else ".rows.json")
    if out is None and dest.resolve() == table_path.resolve():
        msg = f"the default output {str(dest)!r} is the table itself; give --out"
        raise PathClashError(msg)
    tab = TABLES.table.load(table_path)
    tab.export(dest, kind)
    typer.echo(f"{tab.n_states} states -> {dest}", err=str(dest) == STDOUT)

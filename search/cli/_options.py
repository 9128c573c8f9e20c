"""The option vocabulary of ``stackfix``: every option written once, checked by the library.

Each option's type, choices and default come from the library (``search``, ``mjxstack``), and
its value is checked by the library's own rule (:meth:`search.SearchOptions.check`,
:meth:`search.LearnConfig.check`), so a command line and a Python call refuse the same values
with the same words. Choices are enums made from the library's tuples (:func:`choice`).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

import typer

from search.errors import InputError
from search.options import SearchOptions, TieBreak
from search.prevention import METHODS
from search.query import Query
from stackfix.assignments import parse_assignments, parse_names
from stackfix.cli import OneLineErrorsCommand
from stackfix.errors import StackfixError

__all__ = ["checked", "choice", "command", "query", "values_of", "writable"]


def choice(name: str, values: Iterable[str]) -> type[StrEnum]:
    """An enum of the library's choices (typer lists and checks them).

    Examples
    --------
    >>> [m.value for m in choice("Method", ("exact", "logic"))]
    ['exact', 'logic']
    """
    return StrEnum(name, {v.upper().replace("-", "_"): v for v in values})


def checked(check: Callable[[Any], Any]):
    """A typer callback that checks a value with a library rule (a refusal names the option)."""

    def callback(ctx: typer.Context, param: typer.CallbackParam, value):
        if value is None:
            return None
        try:
            return check(value)
        except StackfixError as exc:
            raise typer.BadParameter(str(exc), ctx=ctx, param=param) from None

    return callback


def _writable(path: Path) -> Path:
    """A path a command can write a file to, or an :class:`InputError` saying why not."""
    if path.is_dir():
        msg = f"{str(path)!r} is a folder, not a file"
        raise InputError(msg)
    folder = path.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if folder.exists() and not folder.is_dir():
        msg = f"{str(folder)!r} is a file, so {str(path)!r} cannot be written"
        raise InputError(msg)
    if not os.access(folder, os.W_OK | os.X_OK):
        msg = f"cannot write in {str(folder)!r} (permission denied)"
        raise InputError(msg)
    return path


#: The callback of every output path: refused before any work when it cannot be written.
writable = checked(_writable)


def command(fn) -> typer.Typer:
    """A typer app of the one command ``fn``, with the project's command-line contract."""
    app = typer.Typer(add_completion=False, pretty_exceptions_enable=False)
    app.command(cls=OneLineErrorsCommand)(fn)
    return app


def values_of(assignments: list[str] | None) -> dict[str, str]:
    """An action from ``NAME=VALUE`` arguments (each name once)."""
    vals = parse_assignments(assignments, what="value", error=InputError)
    if not vals:
        msg = "give the action as NAME=VALUE pairs, e.g. xOff_1=0.02 yOff_1=0 dropOff_1=0.01"
        raise InputError(msg)
    return vals


def query(
    *,
    fixed: list[str] | None = None,
    evidence: list[str] | None = None,
    method: str = Query.method,
    samples: int = Query.samples,
    seed: int = Query.seed,
    **options,
) -> Query:
    """The :class:`search.Query` of a command's query options (``options``: the search
    options and ``clip``)."""
    return Query(
        fixed=tuple(parse_names(fixed, what="fixed variable", error=InputError)),
        evidence=parse_assignments(
            evidence, what="evidence", example="onTop_1=1", error=InputError
        ),
        method=Method(method).value,
        samples=samples,
        seed=seed,
        **options,
    )


Method = choice("Method", METHODS)
#: Logic sampling holds its samples in memory: a bound keeps a query to seconds and GBs.
MAX_SAMPLES = 10_000_000

# ---------------------------------------------------------------- the shared options
EPSILON = Annotated[
    float | None,
    typer.Option(
        "--epsilon",
        "-e",
        callback=checked(lambda v: SearchOptions.check("epsilon", v)),
        help="Flag threshold in (0, 1): a plan with P(goal) <= epsilon is corrected; "
        "default: the model's (0.8, the paper's), or the table's.",
    ),
]
TARGET = Annotated[
    float | None,
    typer.Option(
        "--target",
        callback=checked(lambda v: SearchOptions.check("target", v)),
        help="Correct a flagged plan to the closest state with P(goal) > target (>= epsilon); "
        "default: the model's, or epsilon.",
    ),
]
MIN_SUPPORT = Annotated[
    int | None,
    typer.Option(
        "--min-support",
        callback=checked(lambda v: SearchOptions.check("min_support", v)),
        help="Correct only to states whose CPT cells rest on at least this many training "
        "rows; default: the model's, or 0.",
    ),
]
FIXED = Annotated[
    list[str] | None,
    typer.Option(
        "--fixed", help="Variables that may not change (already executed), comma-separated."
    ),
]
EVIDENCE = Annotated[
    list[str] | None, typer.Option("--evidence", help="Observed outcomes, e.g. onTop_1=1.")
]
TIE = Annotated[
    TieBreak | None,
    typer.Option(
        "--tie-break", help="Among equally close solutions: 'first' (paper) or 'best' (highest p)."
    ),
]
METHOD = Annotated[
    Method,
    typer.Option(
        "--method", help="'exact' (vectorised) or 'logic' (logic sampling, as the paper)."
    ),
]
SAMPLES = Annotated[
    int,
    typer.Option(
        "--samples",
        min=1,
        max=MAX_SAMPLES,
        help=f"Logic sampling: forward samples per query (at most {MAX_SAMPLES:,}).",
    ),
]
SEED = Annotated[
    int, typer.Option("--seed", min=0, max=2**64 - 1, help="Logic sampling: seed of the generator.")
]
CLIP = Annotated[
    bool,
    typer.Option(
        "--clip",
        help="Move values outside their variable's range to its nearest end (default: refuse).",
    ),
]
RENDER = Annotated[
    Path | None,
    typer.Option(
        "--render",
        callback=writable,
        help="Simulate (native MuJoCo) and render the action and its correction side by side: "
        "a GIF, with a PNG of their final states beside it.",
    ),
]
JSON = Annotated[bool, typer.Option("--json", help="Print one JSON object instead of a table.")]
VALUES = Annotated[
    list[str] | None,
    typer.Argument(
        help="The action: NAME=VALUE pairs in metres, e.g. xOff_1=0.02.", show_default=False
    ),
]
TABLE = Annotated[
    Path | None,
    typer.Option(
        "--table", help="Answer from this lookup table (refused if built for another model)."
    ),
]
SOURCE = Annotated[Path, typer.Argument(metavar="SOURCE", help="Model or table file.")]
MODEL = Annotated[Path, typer.Argument(metavar="MODEL", help="Model file.")]
